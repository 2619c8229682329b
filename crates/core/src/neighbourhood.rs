//! Neighbourhoods: which robots and obstacles a robot plans against, and which of them its
//! predictor encodes around each neighbour it predicts — as a real robot with a bounded sensing
//! range has them, and so that a robot's step costs the same in a team of 10 or of 200.
//!
//! A body is a candidate when it is within [`Neighbourhood::radius_m`] of the centre.
//! - **Planned against** (the robot's own neighbourhood): the `max_robots` (or `max_obstacles`)
//!   nearest candidates, and beyond that count every body that could reach the robot within the
//!   horizon: one whose closest approach at the current relative velocity, within the horizon,
//!   is under [`Neighbourhood::contact_m`]. Those can matter for a collision; the count only
//!   bounds the others. (A body that turns towards the robot enters the reach set at the next
//!   step, a control period later; the contact distance is the margin for that.)
//! - **Encoded** (around each robot the learned predictor predicts): the `encoded_robots` (or
//!   `encoded_obstacles`) nearest candidates, a hard bound — they shape a prediction, they are
//!   not constraints.
//!
//! A predicted robot costs a decoder run (about four encoder rows), an encoded robot one encoder
//! row, an encoded obstacle a dense layer (almost nothing); hence the defaults. The selection is
//! deterministic (ties broken by index) and returns indices in ascending order, so a
//! neighbourhood that holds everyone gives exactly the full team's computation.

use serde::{Deserialize, Serialize};

use crate::world::Vec3;

/// Neighbourhood settings (the `[planner.neighbourhood]` table, a robot config's
/// `[neighbourhood]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Neighbourhood {
    /// Bodies farther than this from the centre (centre to centre, m) are ignored.
    pub radius_m: f64,
    /// Most other robots predicted and planned against, by distance (reachable ones are kept
    /// beyond it).
    pub max_robots: usize,
    /// Most obstacles planned against, by distance (reachable ones are kept beyond it).
    pub max_obstacles: usize,
    /// A body whose closest approach within the horizon (at the current relative velocity) is
    /// under this is always planned against (m).
    pub contact_m: f64,
    /// Of the robots planned against, the nearest this many get the learned prediction (rnn);
    /// the others are predicted at constant velocity. A bound on the learned cost even when the
    /// reach rule adds robots.
    pub learned_robots: usize,
    /// Most other robots the learned predictor encodes around each robot it predicts (nearest
    /// to that robot).
    pub encoded_robots: usize,
    /// Most obstacles it encodes around each robot it predicts.
    pub encoded_obstacles: usize,
}

impl Default for Neighbourhood {
    /// 12 m; 5 robots and 10 obstacles planned against (reachable ones beyond), 2 m contact;
    /// the 5 nearest predicted by the learned model; 6 robots and 10 obstacles encoded per
    /// prediction (chosen by measurement:
    /// `docs/notes/benchmarks-log.md`, scale). A 6-robot team is whole in it.
    fn default() -> Self {
        Self {
            radius_m: 12.0,
            max_robots: 5,
            max_obstacles: 10,
            contact_m: 2.0,
            learned_robots: 5,
            encoded_robots: 6,
            encoded_obstacles: 10,
        }
    }
}

/// Most bodies a neighbourhood may keep by count (the most robots or obstacles a scenario may
/// have, so this count keeps everyone).
pub const MAX_NEIGHBOURS: usize = 1000;

impl Neighbourhood {
    /// Everyone: no radius (`radius_m = inf` in TOML), counts at [`MAX_NEIGHBOURS`] (the
    /// paper's setting, every robot sees every other).
    pub fn everyone() -> Self {
        Self {
            radius_m: f64::INFINITY,
            max_robots: MAX_NEIGHBOURS,
            max_obstacles: MAX_NEIGHBOURS,
            contact_m: 0.0,
            learned_robots: MAX_NEIGHBOURS,
            encoded_robots: MAX_NEIGHBOURS,
            encoded_obstacles: MAX_NEIGHBOURS,
        }
    }

    /// True when nothing is ever left out.
    pub fn is_everyone(&self) -> bool {
        self.radius_m == f64::INFINITY
            && [
                self.max_robots,
                self.max_obstacles,
                self.learned_robots,
                self.encoded_robots,
                self.encoded_obstacles,
            ]
            .iter()
            .all(|&n| n >= MAX_NEIGHBOURS)
    }

    /// Checks the values; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (String, String)> {
        if !(self.radius_m > 0.0 && (self.radius_m <= 1e4 || self.radius_m == f64::INFINITY)) {
            return Err((
                "radius_m".into(),
                format!("must be in (0, 10000] m or inf, got {}", self.radius_m),
            ));
        }
        for (field, value) in [
            ("max_robots", self.max_robots),
            ("max_obstacles", self.max_obstacles),
            ("learned_robots", self.learned_robots),
            ("encoded_robots", self.encoded_robots),
            ("encoded_obstacles", self.encoded_obstacles),
        ] {
            if value > MAX_NEIGHBOURS {
                return Err((
                    field.into(),
                    format!("must be at most {MAX_NEIGHBOURS}, got {value}"),
                ));
            }
        }
        if !(self.contact_m.is_finite() && (0.0..=100.0).contains(&self.contact_m)) {
            return Err((
                "contact_m".into(),
                format!("must be in [0, 100] m, got {}", self.contact_m),
            ));
        }
        Ok(())
    }
}

/// One candidate of a selection.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    /// The caller's index of the body.
    pub index: usize,
    /// Its position (m).
    pub position_m: Vec3,
    /// Its velocity (m/s).
    pub velocity_mps: Vec3,
}

/// Reusable buffers of a selection (allocation-free once warm).
#[derive(Clone, Debug, Default)]
pub struct Selector {
    scored: Vec<(f64, usize)>,
}

/// Which selection of the [`Neighbourhood`] is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Robots a robot predicts and plans against (`max_robots`, reachable ones beyond).
    PlannedRobots,
    /// Obstacles it plans against (`max_obstacles`, reachable ones beyond).
    PlannedObstacles,
    /// Robots encoded around a predicted robot (`encoded_robots`, a hard bound).
    EncodedRobots,
    /// Obstacles encoded around a predicted robot (`encoded_obstacles`, a hard bound).
    EncodedObstacles,
}

impl Selector {
    /// Writes into `out` (cleared first) the indices, ascending, of the `candidates` in the
    /// neighbourhood of a body at `centre_m` moving at `centre_velocity_mps`, for a horizon of
    /// `horizon_s` seconds.
    pub fn select(
        &mut self,
        settings: &Neighbourhood,
        role: Role,
        centre_m: Vec3,
        centre_velocity_mps: Vec3,
        horizon_s: f64,
        candidates: impl IntoIterator<Item = Candidate>,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let (max, keep_reachable) = match role {
            Role::PlannedRobots => (settings.max_robots, true),
            Role::PlannedObstacles => (settings.max_obstacles, true),
            Role::EncodedRobots => (settings.encoded_robots, false),
            Role::EncodedObstacles => (settings.encoded_obstacles, false),
        };
        if settings.is_everyone() {
            out.extend(candidates.into_iter().map(|c| c.index));
            out.sort_unstable();
            return;
        }
        // Score: distance, with bodies that could reach the centre scored below every other.
        self.scored.clear();
        let radius_sq = settings.radius_m * settings.radius_m;
        for c in candidates {
            let d_sq = distance_sq(&c.position_m, &centre_m);
            if !(d_sq <= radius_sq) {
                continue;
            }
            let d = d_sq.sqrt();
            let reachable = keep_reachable
                && closest_approach_m(
                    &sub(&c.position_m, &centre_m),
                    &sub(&c.velocity_mps, &centre_velocity_mps),
                    horizon_s,
                ) <= settings.contact_m;
            let score = if reachable { d - 1e6 } else { d };
            self.scored.push((score, c.index));
        }
        let reachable = self.scored.iter().filter(|(s, _)| *s < 0.0).count();
        let keep = max.max(reachable);
        if self.scored.len() > keep {
            let order =
                |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            self.scored.select_nth_unstable_by(keep, order);
            self.scored.truncate(keep);
        }
        out.extend(self.scored.iter().map(|&(_, i)| i));
        out.sort_unstable();
    }
}

/// The smallest distance (m) within `horizon_s` seconds between two bodies `relative_m` apart
/// closing at the constant relative velocity `relative_mps`.
pub fn closest_approach_m(relative_m: &Vec3, relative_mps: &Vec3, horizon_s: f64) -> f64 {
    let vv = dot(relative_mps, relative_mps);
    let t = if vv > 0.0 {
        (-dot(relative_m, relative_mps) / vv).clamp(0.0, horizon_s)
    } else {
        0.0
    };
    let at = [
        relative_m[0] + t * relative_mps[0],
        relative_m[1] + t * relative_mps[1],
        relative_m[2] + t * relative_mps[2],
    ];
    dot(&at, &at).sqrt()
}

fn distance_sq(a: &Vec3, b: &Vec3) -> f64 {
    let d = sub(a, b);
    dot(&d, &d)
}

fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bodies at x = 0, 1, … m, each moving at `vx` m/s.
    fn line(n: usize, vx: f64) -> Vec<Candidate> {
        (0..n)
            .map(|i| Candidate {
                index: i,
                position_m: [i as f64, 0.0, 0.0],
                velocity_mps: [vx, 0.0, 0.0],
            })
            .collect()
    }

    fn select(settings: &Neighbourhood, centre_vx: f64, candidates: &[Candidate]) -> Vec<usize> {
        let mut out = Vec::new();
        Selector::default().select(
            settings,
            Role::PlannedRobots,
            [0.0; 3],
            [centre_vx, 0.0, 0.0],
            1.0,
            candidates.iter().copied(),
            &mut out,
        );
        out
    }

    #[test]
    fn keeps_the_nearest_within_the_radius_in_index_order() {
        let settings = Neighbourhood {
            radius_m: 6.5,
            max_robots: 3,
            contact_m: 0.0,
            ..Neighbourhood::default()
        };
        // Bodies at 0..10 m; reversed input order changes nothing.
        let mut bodies = line(10, 0.0);
        bodies.reverse();
        assert_eq!(select(&settings, 0.0, &bodies), vec![0, 1, 2]);
        let wide = Neighbourhood {
            max_robots: 100,
            ..settings
        };
        assert_eq!(select(&wide, 0.0, &bodies), (0..=6).collect::<Vec<_>>());
    }

    #[test]
    fn bodies_that_can_reach_the_centre_are_kept_beyond_the_count() {
        let settings = Neighbourhood {
            radius_m: 20.0,
            max_robots: 2,
            contact_m: 1.0,
            encoded_robots: 2,
            ..Neighbourhood::default()
        };
        // Standing still: reach 1 m, only the two nearest.
        assert_eq!(select(&settings, 0.0, &line(10, 0.0)), vec![0, 1]);
        // Moving the same way: nobody closes in.
        assert_eq!(select(&settings, 2.0, &line(10, 2.0)), vec![0, 1]);
        // Closing head-on at 4 m/s for 1 s: everything within 1 + 4 m is kept.
        assert_eq!(
            select(&settings, 2.0, &line(10, -2.0)),
            (0..=5).collect::<Vec<_>>()
        );
        // Encoded neighbours are a hard bound.
        let mut out = Vec::new();
        Selector::default().select(
            &settings,
            Role::EncodedRobots,
            [0.0; 3],
            [2.0, 0.0, 0.0],
            1.0,
            line(10, -2.0),
            &mut out,
        );
        assert_eq!(out, vec![0, 1]);
    }

    #[test]
    fn closest_approach_within_the_horizon() {
        // Head-on at 1 m/s from 5 m: 4 m after 1 s, contact after 5 s.
        assert!((closest_approach_m(&[5.0, 0.0, 0.0], &[-1.0, 0.0, 0.0], 1.0) - 4.0).abs() < 1e-12);
        assert!(closest_approach_m(&[5.0, 0.0, 0.0], &[-1.0, 0.0, 0.0], 6.0) < 1e-12);
        // Passing 3 m to the side: never closer than 3 m.
        assert!((closest_approach_m(&[2.0, 3.0, 0.0], &[-4.0, 0.0, 0.0], 2.0) - 3.0).abs() < 1e-12);
        // Moving apart: now is the closest.
        assert!((closest_approach_m(&[2.0, 0.0, 0.0], &[1.0, 0.0, 0.0], 2.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn everyone_keeps_everyone_and_checks_pass() {
        let all = Neighbourhood::everyone();
        all.check().unwrap();
        Neighbourhood::default().check().unwrap();
        assert_eq!(select(&all, 0.0, &line(50, 0.0)).len(), 50);
        let bad = Neighbourhood {
            radius_m: -1.0,
            ..Neighbourhood::default()
        };
        assert_eq!(bad.check().unwrap_err().0, "radius_m");
    }
}
