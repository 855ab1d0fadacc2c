//! The `[gait]` section: who sequences the steps, how a step is known to have landed, and
//! how the next foothold is chosen.

use planner_api::{SettingError, Validate};
use serde::{Deserialize, Serialize};

/// How the next foothold is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// Sequences of the next footholds, the first of the best one executed.
    Lookahead,
    /// The thesis: the current frame's best window.
    Greedy,
}

impl Policy {
    /// Both policies, in the order studies report them.
    pub const BOTH: [Policy; 2] = [Policy::Lookahead, Policy::Greedy];

    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Policy::Lookahead => "lookahead",
            Policy::Greedy => "greedy",
        }
    }
}

impl std::fmt::Display for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Footholds per sequence searched by `lookahead`.
pub const DEFAULT_LOOKAHEAD_STEPS: usize = 3;

/// The most footholds per sequence (the search grows as the candidates to this power).
pub const MAX_LOOKAHEAD_STEPS: usize = 4;

/// Who sequences the node's steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GaitSource {
    /// The node: it reads the stance from the joint status and alternates the feet.
    Internal,
    /// A gait state machine on the gait-state channel.
    Lcm,
}

/// The step sequencing of the node and of the simulated walks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitConfig {
    /// Who sequences the steps.
    pub source: GaitSource,
    /// After a step's trajectory ends, the legs have arrived when every joint it drives is
    /// within this of its last sample (deg).
    pub arrival_tolerance_deg: f64,
    /// Both feet stay on the floor this long after arriving before the next step (s).
    pub double_support_s: f64,
    /// Feet whose heels differ in height by more than this are not both on the floor: no
    /// step is planned from such a stance (m).
    pub standing_tolerance_m: f64,
    /// The footstep policy.
    pub footsteps: Policy,
    /// Footholds per `lookahead` sequence.
    pub lookahead_steps: usize,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            source: GaitSource::Internal,
            arrival_tolerance_deg: 3.0,
            double_support_s: 0.3,
            standing_tolerance_m: 0.02,
            footsteps: Policy::Lookahead,
            lookahead_steps: DEFAULT_LOOKAHEAD_STEPS,
        }
    }
}

impl Validate for GaitConfig {
    const SECTION: &'static str = "gait";

    fn validate(&self) -> Result<(), SettingError> {
        for (k, v, lo, hi) in [
            ("arrival_tolerance_deg", self.arrival_tolerance_deg, 0.01, 30.0),
            ("double_support_s", self.double_support_s, 0.0, 10.0),
            ("standing_tolerance_m", self.standing_tolerance_m, 0.001, 0.2),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Self::invalid(k, v, format!("in [{lo}, {hi}]")));
            }
        }
        if !(1..=MAX_LOOKAHEAD_STEPS).contains(&self.lookahead_steps) {
            return Err(Self::invalid(
                "lookahead_steps",
                self.lookahead_steps,
                format!("in [1, {MAX_LOOKAHEAD_STEPS}]"),
            ));
        }
        Ok(())
    }
}
