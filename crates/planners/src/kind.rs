//! The planner registry: every planner family by name, in one place.

use serde::{Deserialize, Serialize};

/// A planner family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// Decentralized NMPC, neighbours predicted by the interaction-aware LSTM (the paper's
    /// "Decen. (RNN)").
    Rnn,
    /// Centralized sequential NMPC with shared plans (the paper's "Cen. Comm."; communicates).
    Centralized,
    /// The same NMPC team with plans shared but no order: every robot plans at once against the
    /// others' previous-step plans (communicates; a bound, not a planner of the paper).
    SharedPlans,
    /// Decentralized NMPC, neighbours predicted at constant velocity (the paper's "Decen. (CVM)").
    Cvm,
    /// Decentralized buffered Voronoi cells with the same NMPC (the paper's "Decen. (BVC)").
    Bvc,
    /// Reference baseline: saturated feedback to the goal, no collision avoidance.
    GoToGoal,
}

impl PlannerKind {
    /// Every planner family.
    pub const ALL: [PlannerKind; 6] = [
        PlannerKind::Rnn,
        PlannerKind::Centralized,
        PlannerKind::SharedPlans,
        PlannerKind::Cvm,
        PlannerKind::Bvc,
        PlannerKind::GoToGoal,
    ];

    /// The name used on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Rnn => "rnn",
            PlannerKind::Centralized => "centralized",
            PlannerKind::SharedPlans => "shared-plans",
            PlannerKind::Cvm => "cvm",
            PlannerKind::Bvc => "bvc",
            PlannerKind::GoToGoal => "go-to-goal",
        }
    }

    /// One line on what it is.
    pub fn about(self) -> &'static str {
        match self {
            PlannerKind::Rnn => "decentralized NMPC, neighbours predicted by the interaction-aware LSTM (the paper's Decen. RNN; the shipped default model unless another is given)",
            PlannerKind::Centralized => "centralized sequential NMPC with shared plans (the paper's Cen. Comm.; communicates)",
            PlannerKind::SharedPlans => "the same NMPC team planning at once against each other's previous plans, no order (communicates; not a planner of the paper)",
            PlannerKind::Cvm => "decentralized NMPC, neighbours predicted at constant velocity (the paper's Decen. CVM)",
            PlannerKind::Bvc => "decentralized buffered Voronoi cells with the same NMPC (the paper's Decen. BVC)",
            PlannerKind::GoToGoal => "reference baseline: saturated feedback to the goal, no collision avoidance (not a planner of the paper)",
        }
    }

    /// True for the planners that read other robots' plans (they cannot be per-robot
    /// controllers).
    pub fn communicates(self) -> bool {
        matches!(self, PlannerKind::Centralized | PlannerKind::SharedPlans)
    }

    /// True for the planners that predict their neighbours (and can compensate latency).
    pub fn predicts(self) -> bool {
        matches!(self, PlannerKind::Cvm | PlannerKind::Rnn)
    }

    /// True when the planner needs a learned model.
    pub fn needs_model(self) -> bool {
        self == PlannerKind::Rnn
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown planner name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown planner `{0}` (known: rnn, centralized, shared-plans, cvm, bvc, go-to-goal)")]
pub struct UnknownPlanner(pub String);

impl std::str::FromStr for PlannerKind {
    type Err = UnknownPlanner;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownPlanner(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_serde() {
        for kind in PlannerKind::ALL {
            assert_eq!(kind.name().parse::<PlannerKind>(), Ok(kind));
            assert_eq!(
                serde_json::to_string(&kind).unwrap(),
                format!("\"{}\"", kind.name())
            );
        }
        let err = "rrn".parse::<PlannerKind>().unwrap_err().to_string();
        assert!(err.contains("rrn") && err.contains("go-to-goal"));
    }
}
