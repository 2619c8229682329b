//! Development aid: closed-loop prediction error of the learned model vs CVM inside an RNN-MPC episode.
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::{AgentObservation, Decentralized, RobotPlanner, Simulation};
use swarmcast_lstm::LstmPredictor;
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::{ConstantVelocityPredictor, PredictiveMpc};

fn main() {
    let model = std::env::args()
        .nth(1)
        .unwrap_or("models/interaction".into());
    let p = LstmPredictor::load_dir(std::path::Path::new(&model)).unwrap();
    let use_cvm = std::env::args().nth(2).is_some();
    let s = Generator::AsymmetricSwap.generate(0, 0);
    let robots: Vec<Box<dyn RobotPlanner>> = (0..6)
        .map(|_| {
            if use_cvm {
                Box::new(PredictiveMpc::new(
                    ConstantVelocityPredictor,
                    MpcConfig::default(),
                    6,
                    0,
                )) as Box<dyn RobotPlanner>
            } else {
                Box::new(PredictiveMpc::new(p.clone(), MpcConfig::default(), 6, 0))
                    as Box<dyn RobotPlanner>
            }
        })
        .collect();
    let mut team = Decentralized::new(robots).sequential();
    let log = Simulation::new(&s, 1).run(&mut team);
    let m = swarmcast_core::metrics::EpisodeMetrics::from_log(&log);
    println!(
        "collision {} min sep {:.3}",
        m.collision, m.min_separation_m
    );
    let mut lstm = p.clone();
    let mut cvm = ConstantVelocityPredictor;
    for t in [10usize, 30, 50, 70, 90] {
        if t + 21 > log.frames.len() {
            break;
        }
        let mut mem = ObservationMemory::new(20);
        for k in t.saturating_sub(19)..=t {
            let f = &log.frames[k];
            let r: Vec<AgentObservation> = f
                .states
                .iter()
                .map(|s| AgentObservation {
                    position: [s[0], s[1], s[2]],
                    velocity: [s[3], s[4], s[5]],
                })
                .collect();
            mem.record_frame(k, 0.05, &r, &[]);
        }
        let q: Vec<usize> = (1..6).collect();
        let mut a = vec![[0.0; 3]; 100];
        let mut b = vec![[0.0; 3]; 100];
        lstm.predict(&mem, 0, &q, 20, &mut a);
        cvm.predict(&mem, 0, &q, 20, &mut b);
        let truth = |qi: usize, k: usize| {
            let s = &log.frames[t + 1 + k].states[q[qi]];
            [s[0], s[1], s[2]]
        };
        let err = |v: &Vec<[f64; 3]>| {
            (0..5)
                .map(|qi| swarmcast_core::world::distance(&v[qi * 20 + 19], &truth(qi, 19)))
                .sum::<f64>()
                / 5.0
        };
        let st = &log.frames[t].states[1];
        println!("t={t}: 1s error lstm {:.3} cvm {:.3}; robot1 v=({:.2},{:.2}) lstm p20=({:.2},{:.2}) truth=({:.2},{:.2})", err(&a), err(&b), st[3], st[4], a[19][0], a[19][1], truth(0, 19)[0], truth(0, 19)[1]);
    }
}
