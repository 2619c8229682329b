//! Human-readable tables: one episode's metrics, and Table I from summaries.

use swarmcast_core::metrics::{EpisodeMetrics, Summary};

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// A plain-text table of one episode: one row per robot, then the episode totals.
pub fn episode_table(m: &EpisodeMetrics) -> String {
    let mut s = format!(
        "scenario {}  planner {}{}  seed {}\n",
        m.scenario,
        m.planner,
        m.model
            .as_ref()
            .map_or_else(String::new, |model| format!("  model {model}")),
        m.seed
    );
    s.push_str("robot  reached  duration (s)  length (m)  avg speed (m/s)\n");
    for (i, r) in m.robots.iter().enumerate() {
        let speed = r.duration_s.filter(|d| *d > 0.0).map(|d| r.length_m / d);
        s.push_str(&format!(
            "{i:>5}  {:>7}  {:>12}  {:>10.2}  {:>15}\n",
            if r.reached { "yes" } else { "no" },
            fmt_opt(r.duration_s, 2),
            r.length_m,
            fmt_opt(speed, 2)
        ));
    }
    s.push_str(&format!(
        "collision: {} (robot–robot events {}, robot–obstacle events {})  time-out: {}\n",
        if m.collision { "YES" } else { "no" },
        m.robot_robot_collisions,
        m.robot_obstacle_collisions,
        if m.timeout { "YES" } else { "no" }
    ));
    s.push_str(&format!(
        "min separation {:.3} m  solver failures {}  planning time per robot-step p50 {:.3} / p99 {:.3} / max {:.3} ms  ({} steps, {:.2} s simulated)\n",
        m.min_separation_m, m.solver_failures, m.step_time_ms.p50, m.step_time_ms.p99, m.step_time_ms.max, m.steps, m.sim_time_s
    ));
    s
}

/// Table I in Markdown: one row per (scenario, planner); below it, for each mixed team, how
/// many instances had a collision of the team's own robots.
pub fn summary_markdown(rows: &[Summary]) -> String {
    let mut s = String::from(
        "| Scenario | Planner | Instances | Coll. instances | Time-outs | Solver failures | Length min (m) | Length mean ± std (m) | Length max (m) | Duration min (s) | Duration mean ± std (s) | Duration max (s) | Avg speed (m/s) | Min sep. (m) | Step time p50 / p99 / max (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (lmin, lmean, lmax) =
            r.length_m
                .map_or(("—".into(), "—".into(), "—".into()), |l| {
                    (
                        format!("{:.2}", l.min),
                        format!("{:.2} ± {:.2}", l.mean, l.std),
                        format!("{:.2}", l.max),
                    )
                });
        let (dmin, dmean, dmax) =
            r.duration_s
                .map_or(("—".into(), "—".into(), "—".into()), |d| {
                    (
                        format!("{:.2}", d.min),
                        format!("{:.2} ± {:.2}", d.mean, d.std),
                        format!("{:.2}", d.max),
                    )
                });
        let speed = r
            .speed_mps
            .map_or("—".into(), |v| format!("{:.2} ± {:.2}", v.mean, v.std));
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {lmin} | {lmean} | {lmax} | {dmin} | {dmean} | {dmax} | {speed} | {:.3} | {:.3} / {:.3} / {:.3} |\n",
            r.scenario,
            r.planner,
            r.instances,
            r.collision_instances,
            r.timeouts,
            r.solver_failures,
            r.min_separation_m,
            r.step_time_ms.p50,
            r.step_time_ms.p99,
            r.step_time_ms.max
        ));
    }
    // A mixed team's own robots, apart from the robots of the other planner.
    for r in rows {
        if let Some(own) = r.own_robot_collision_instances {
            let (n, any) = (r.instances, r.collision_instances);
            s.push_str(&format!("\n{} / {}: {own} of {n} instances with a collision of the team's own robots ({any} with any)\n", r.scenario, r.planner));
        }
    }
    s
}
