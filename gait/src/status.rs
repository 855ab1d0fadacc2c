//! A step's status in every report: the plan's status when one was planned, or why not.

use perception::Verdict;
use planner_api::PlanStatus;
use serde::{Deserialize, Serialize};

/// How a step came out, as walks, studies and the simulated world report it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepStatus {
    /// Planned; the solver certified it optimal.
    Optimal,
    /// Planned and feasible.
    Feasible,
    /// Planned at reduced solver accuracy, accepted by the referee.
    Approximate,
    /// A trajectory arrived without a swing plan saying how it was planned.
    Planned,
    /// The swing track is blocked: nothing planned into it.
    Blocked,
    /// The swing track has no valid window.
    NoValidWindow,
    /// The swing track ends at a drop before any valid foothold.
    Drop,
    /// The planner, the kinematics or a gate refused the step.
    Infeasible,
    /// The look-ahead found no admissible foothold in view.
    NoAdmissibleStep,
    /// Perception refused the frame.
    PerceptionFailed,
}

impl StepStatus {
    /// Its name in reports, as it serialises.
    pub fn as_str(self) -> &'static str {
        match self {
            StepStatus::Optimal => "optimal",
            StepStatus::Feasible => "feasible",
            StepStatus::Approximate => "approximate",
            StepStatus::Planned => "planned",
            StepStatus::Blocked => "blocked",
            StepStatus::NoValidWindow => "no-valid-window",
            StepStatus::Drop => "drop",
            StepStatus::Infeasible => "infeasible",
            StepStatus::NoAdmissibleStep => "no-admissible-step",
            StepStatus::PerceptionFailed => "perception-failed",
        }
    }

    /// Whether a trajectory was planned.
    pub fn is_planned(self) -> bool {
        matches!(
            self,
            StepStatus::Optimal | StepStatus::Feasible | StepStatus::Approximate | StepStatus::Planned
        )
    }
}

impl std::fmt::Display for StepStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<PlanStatus> for StepStatus {
    fn from(s: PlanStatus) -> Self {
        match s {
            PlanStatus::Optimal => StepStatus::Optimal,
            PlanStatus::Feasible => StepStatus::Feasible,
            // `Approximate`, and any status a later planner-api adds: the weakest claim.
            _ => StepStatus::Approximate,
        }
    }
}

impl From<Verdict> for StepStatus {
    /// The status of a step not planned into a track of this verdict: a free or obstacle
    /// track without a foothold has no valid window.
    fn from(v: Verdict) -> Self {
        match v {
            Verdict::Blocked => StepStatus::Blocked,
            Verdict::Drop => StepStatus::Drop,
            Verdict::NoValidWindow | Verdict::Free | Verdict::Obstacle => StepStatus::NoValidWindow,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The name it reports is the one it serialises to.
    #[test]
    fn names_are_the_serialised_ones() {
        for s in [
            StepStatus::Optimal,
            StepStatus::Feasible,
            StepStatus::Approximate,
            StepStatus::Planned,
            StepStatus::Blocked,
            StepStatus::NoValidWindow,
            StepStatus::Drop,
            StepStatus::Infeasible,
            StepStatus::NoAdmissibleStep,
            StepStatus::PerceptionFailed,
        ] {
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{}\"", s.as_str()));
        }
    }
}
