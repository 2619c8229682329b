//! The centralized sequential planner (the paper's "Cen. Comm."; spec §3): robots plan in order
//! i = 1…n; robot i avoids this step's plans of robots j < i and the previous step's plans of
//! robots j > i. It communicates by design, and it is the source of the demonstration data.
//!
//! Unlike the original, the previous step's plans are **time-shifted** by one stage before use:
//! their stage k + 1 is the position at the ego's stage k (the last stage is extrapolated
//! linearly). At the first step, robots without a plan are predicted at constant velocity.

use swarmcast_core::config::GuideSettings;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::{RobotCommand, TeamPlanner, TeamView};
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{MpcConfig, Nmpc, SolveReport};

use crate::prediction::{add_cvm_obstacles, constant_velocity, fill_command, shifted_stage};

/// Sequential NMPC for the whole team with shared plans.
pub struct Centralized {
    controllers: Vec<Nmpc>,
    plans: Vec<Vec<Vec3>>,
    planned_this_step: Vec<bool>,
    has_plan: Vec<bool>,
    /// This step's plans while the previous ones are still read (simultaneous order only).
    next_plans: Option<Vec<Vec<Vec3>>>,
    /// Who plans first, second, …: a permutation of the robots.
    order: Vec<usize>,
    /// Report of each robot's last solve.
    pub last_reports: Vec<Option<SolveReport>>,
    probe: Option<ReferenceProbe>,
    guide: GuideSettings,
}

/// Robot 0's problem re-solved by a high-accuracy solver at every `every`-th step.
struct ReferenceProbe {
    every: usize,
    step: usize,
    reference: Nmpc,
    gaps: Vec<f64>,
}

impl Centralized {
    /// One NMPC per robot for a team of `robots` among up to `obstacles` obstacles.
    pub fn new(cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        let n = cfg.horizon();
        Self {
            controllers: (0..robots)
                .map(|i| {
                    Nmpc::new(
                        cfg.clone().for_robot(i as u64),
                        robots.saturating_sub(1),
                        obstacles,
                    )
                })
                .collect(),
            guide: GuideSettings::default(),
            plans: vec![vec![[0.0; 3]; n]; robots],
            planned_this_step: vec![false; robots],
            has_plan: vec![false; robots],
            next_plans: None,
            order: (0..robots).collect(),
            last_reports: vec![None; robots],
            probe: None,
        }
    }

    /// The team of `scenario`, with everything its `[planner]` table says: its NMPC
    /// (`[planner.mpc]`, with the scenario's vehicle, radius and world), its aiming rules
    /// (`[planner.guide]`) and its order (`[planner.centralized]`); or, `simultaneous`, the same
    /// team with no order (`shared-plans`).
    pub fn for_scenario(scenario: &Scenario, simultaneous: bool) -> Self {
        let (cfg, robots, obstacles) = (
            MpcConfig::for_scenario(scenario),
            scenario.robots.len(),
            scenario.obstacles.len(),
        );
        let team = if simultaneous {
            Self::simultaneous(cfg, robots, obstacles)
        } else {
            let starts: Vec<_> = scenario.robots.iter().map(|r| r.start_m).collect();
            Self::new(cfg, robots, obstacles)
                .with_order(scenario.planner.centralized.order(&starts))
        };
        team.with_guide(scenario.planner.guide)
    }

    /// The same team planning **simultaneously** ("shared-plans"): every robot solves against
    /// the others' previous-step plans (time-shifted), none sees a plan of this step, so no robot
    /// has priority. The plans still travel between robots: it communicates.
    pub fn simultaneous(cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        let n = cfg.horizon();
        Self {
            next_plans: Some(vec![vec![[0.0; 3]; n]; robots]),
            ..Self::new(cfg, robots, obstacles)
        }
    }

    /// The same team planning in `order` (a permutation of the robots; by index by default,
    /// see [`swarmcast_core::config::CentralizedSettings::order`]). Each robot still reads this
    /// step's plans of the robots before it and the previous step's of those after it.
    ///
    /// # Panics
    /// If `order` is not a permutation of `0..robots`.
    pub fn with_order(mut self, order: Vec<usize>) -> Self {
        let mut seen = vec![false; self.controllers.len()];
        for &i in &order {
            assert!(
                i < seen.len() && !seen[i],
                "plan order {order:?} is not a permutation"
            );
            seen[i] = true;
        }
        assert_eq!(
            order.len(),
            seen.len(),
            "plan order {order:?} is not a permutation"
        );
        self.order = order;
        self
    }

    /// The same team, aiming round static obstacles as `guide` says (on by default; the
    /// right-hand rule is the decentralized planners' and does not apply here).
    pub fn with_guide(mut self, guide: GuideSettings) -> Self {
        self.guide = guide;
        self
    }

    /// The order in which the robots plan (it does not matter when they plan simultaneously).
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// True when the robots plan at once instead of in order ([`Centralized::simultaneous`]).
    pub fn is_simultaneous(&self) -> bool {
        self.next_plans.is_some()
    }

    /// Each robot's latest plan: its positions (m) at the N stages after the state it planned
    /// from (stage k one step plus k after it).
    pub fn plans(&self) -> &[Vec<Vec3>] {
        &self.plans
    }

    /// Also solves robot 0's problem at every `every`-th step with `reference` settings (e.g. a
    /// tight tolerance and many iterations) from the same warm start, and records the relative
    /// cost gap (J − J_ref) / |J_ref| of the planner's own solution ([`Centralized::reference_gaps`]).
    /// For measurements only: the reference solves cost far more than the planner's.
    pub fn with_reference_probe(mut self, every: usize, reference: MpcConfig) -> Self {
        let others = self.controllers.len().saturating_sub(1);
        self.probe = Some(ReferenceProbe {
            every: every.max(1),
            step: 0,
            reference: Nmpc::new(reference, others, 0),
            gaps: Vec::new(),
        });
        self
    }

    /// The relative cost gaps recorded by the reference probe (empty without one).
    pub fn reference_gaps(&self) -> &[f64] {
        self.probe.as_ref().map_or(&[], |p| &p.gaps)
    }
}

impl TeamPlanner for Centralized {
    fn name(&self) -> String {
        if self.is_simultaneous() {
            "shared-plans".into()
        } else {
            "centralized".into()
        }
    }

    fn communicates(&self) -> bool {
        true
    }

    fn plan_team(&mut self, view: &TeamView<'_>, out: &mut [RobotCommand]) {
        let n_robots = self.controllers.len();
        assert_eq!(n_robots, view.states.len(), "one controller per robot");
        self.planned_this_step.iter_mut().for_each(|p| *p = false);
        for step in 0..n_robots {
            let i = self.order[step];
            let start = std::time::Instant::now();
            let mpc = &mut self.controllers[i];
            let horizon = mpc.config().horizon();
            let dt = view.dt_s;
            let goal = crate::guide::goal_for(
                &self.guide,
                mpc.config().robot_radius_m,
                &view.states[i],
                view.goals[i],
                view.obstacles,
            );
            mpc.set_state_and_goal(&view.states[i], goal);
            mpc.clear_neighbours();
            for j in (0..n_robots).filter(|&j| j != i) {
                let plan = &self.plans[j];
                if self.planned_this_step[j] {
                    // Planned this step: its stages line up with ours.
                    mpc.add_robot(plan.iter().copied());
                } else if self.has_plan[j] {
                    // Planned last step: one stage older.
                    mpc.add_robot((1..=horizon).map(|k| shifted_stage(plan, k)));
                } else {
                    let r = &view.robots[j];
                    mpc.add_robot(
                        (1..=horizon).map(|k| constant_velocity(&r.position, &r.velocity, k, dt)),
                    );
                }
            }
            add_cvm_obstacles(mpc, view.obstacles, dt);
            let probed = match &mut self.probe {
                Some(probe) if i == 0 => {
                    let due = probe.step % probe.every == 0;
                    probe.step += 1;
                    if due {
                        probe.reference.copy_problem_from(mpc);
                    }
                    due
                }
                _ => false,
            };
            let report = mpc.solve();
            if probed {
                let probe = self.probe.as_mut().expect("probed");
                let reference = probe.reference.solve();
                if report.cost.is_finite() && reference.cost.is_finite() && !reference.failed() {
                    probe
                        .gaps
                        .push((report.cost - reference.cost) / reference.cost.abs().max(1e-9));
                }
            }
            match &mut self.next_plans {
                Some(next) => next[i].copy_from_slice(mpc.plan()),
                None => {
                    self.plans[i].copy_from_slice(mpc.plan());
                    self.planned_this_step[i] = true;
                    self.has_plan[i] = true;
                }
            }
            let command = &mut out[i];
            fill_command(mpc, &report, command);
            command.planning_time_s = start.elapsed().as_secs_f64();
            self.last_reports[i] = Some(report);
        }
        if let Some(next) = &mut self.next_plans {
            // Everyone has planned: this step's plans become the ones the next step reads.
            std::mem::swap(&mut self.plans, next);
            self.has_plan.iter_mut().for_each(|h| *h = true);
        }
    }
}
