//! Times the bare forward pass (no feature extraction) for a given team:
//! `cargo run --release -p swarmcast-lstm --example forward_timing -- models/interaction 20 10`
//! (robots, obstacles, calls, and optionally the other robots each prediction encodes, which
//! default to every other robot, and the products, `f32` or `bf16`, which default to the
//! model's).

use std::time::Instant;

use swarmcast_lstm::{Network, Products, Workspace};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = args.get(1).map_or("models/interaction", String::as_str);
    let robots: usize = args.get(2).map_or(6, |s| s.parse().expect("robots"));
    let obstacles: usize = args.get(3).map_or(0, |s| s.parse().expect("obstacles"));
    let calls: usize = args.get(4).map_or(500, |s| s.parse().expect("calls"));
    let net = Network::load_dir(std::path::Path::new(dir)).expect("model");
    let encoded: Option<usize> = args.get(5).map(|s| s.parse().expect("encoded robots"));
    let (t_o, q) = (net.config.history, robots - 1);
    let k = encoded.unwrap_or(robots - 1);
    let mut s = 1u32;
    let mut rnd = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0
            })
            .collect()
    };
    let query = rnd(q * t_o * 3);
    let others = rnd(q * k * t_o * 6);
    let obs = rnd(q * obstacles * 6);
    // A conditioned model told the true states.
    let condition = vec![0.0; net.config.condition_inputs()];
    let mut ws = Workspace::default();
    ws.products = args.get(6).map(|s| match s.as_str() {
        "f32" => Products::F32,
        "bf16" => Products::Bf16,
        other => panic!("products: f32 or bf16, not {other}"),
    });
    let mut times = Vec::with_capacity(calls);
    for _ in 0..calls {
        let start = Instant::now();
        std::hint::black_box(
            net.forward(&mut ws, q, &query, k, &others, obstacles, &obs, &condition),
        );
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{q} predicted robots, each with {k} robots and {obstacles} obstacles, {} products: forward p50 {:.3} ms, min {:.3} ms",
        ws.products.unwrap_or(net.config.products),
        times[calls / 2],
        times[0]
    );
}
