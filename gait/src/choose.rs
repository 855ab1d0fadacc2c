//! The next step: the footstep policy's footholds, best first, each planned and gated
//! until one passes. `walk`, the simulated world's walks and `exoplan node` all choose
//! their steps here, and get a typed answer: the [`SafeStep`], or why there is none.

use std::time::Instant;

use perception::memory::MemorySettings;
use perception::{FootholdAnalysis, Verdict};
use planner_api::kinematics::Side;
use planner_api::safe_step::SafeStep;
use planner_api::{PlanError, SwingPlanner};

use crate::footsteps::{Lookahead, Stance};
use crate::pipeline::{self, GaitState, Settings, Step, plan_step};
use crate::settings::Policy;

/// Footholds of the look-ahead's ranking tried, best first, before the step is given up.
pub const MAX_FOOTHOLD_TRIES: usize = 4;

/// The footstep policy and its depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootstepOptions {
    /// The footstep policy.
    pub policy: Policy,
    /// Footholds per `lookahead` sequence.
    pub lookahead_steps: usize,
    /// What a `lookahead` foothold keeps from every obstacle beyond the swing's
    /// enlargement (m): `[memory] drift_margin_m` when the step is planned from the terrain
    /// memory, 0 from the frame alone.
    pub landing_margin_m: f64,
}

impl Default for FootstepOptions {
    /// `lookahead` at its default depth with no landing margin, as from the frame alone:
    /// [`GaitConfig::footstep_options`](crate::settings::GaitConfig::footstep_options)
    /// gives a configuration's, the memory's drift margin with it.
    fn default() -> Self {
        Self {
            policy: Policy::Lookahead,
            lookahead_steps: crate::settings::DEFAULT_LOOKAHEAD_STEPS,
            landing_margin_m: 0.0,
        }
    }
}

impl crate::settings::GaitConfig {
    /// The footstep policy and its depth these settings choose, with `memory`'s drift
    /// margin when it is on.
    pub fn footstep_options(&self, memory: &MemorySettings) -> FootstepOptions {
        FootstepOptions {
            policy: self.footsteps,
            lookahead_steps: self.lookahead_steps,
            landing_margin_m: if memory.enabled {
                memory.drift_margin_m
            } else {
                0.0
            },
        }
    }
}

/// Why no step was chosen.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NoStep {
    /// The swing track is blocked, has no valid window or ends at a drop.
    #[error("the {side} track is {verdict}")]
    Blocked {
        /// The swing leg.
        side: Side,
        /// Its track's verdict.
        verdict: Verdict,
    },
    /// The look-ahead found no admissible foothold in view.
    #[error("no admissible step for the {side} foot in view{}", drop_y_m.map_or(String::new(), |y| format!(" (a drop {y:.2} m ahead)")))]
    NoAdmissibleStep {
        /// The swing leg.
        side: Side,
        /// A drop ahead in the swing track, when that is what stopped it (m, robot frame).
        drop_y_m: Option<f64>,
    },
    /// The planner, the kinematics or a gate refused every foothold tried.
    #[error("{0}")]
    Infeasible(PlanError),
    /// The step could not even be posed.
    #[error("{0}")]
    NotPosed(pipeline::Error),
}

impl NoStep {
    /// Its status in reports: `blocked`, `no-valid-window`, `drop`, `no-admissible-step` or
    /// `infeasible`.
    pub fn status(&self) -> crate::StepStatus {
        match self {
            NoStep::Blocked { verdict, .. } => crate::StepStatus::from(*verdict),
            NoStep::NoAdmissibleStep { .. } => crate::StepStatus::NoAdmissibleStep,
            NoStep::Infeasible(_) | NoStep::NotPosed(_) => crate::StepStatus::Infeasible,
        }
    }

    /// Whether it is the swing track's verdict (nothing was planned into it), rather than a
    /// step that was tried and refused.
    pub fn is_blocked(&self) -> bool {
        matches!(self, NoStep::Blocked { .. })
    }
}

/// A step chosen and planned, or why not, and the footstep policy's time.
#[derive(Debug)]
pub struct Chosen {
    /// The step that passed every gate.
    pub step: Result<Box<SafeStep>, NoStep>,
    /// The footstep policy's wall time (s).
    pub footstep_s: f64,
}

/// The next step from `analysis` (robot frame, origin under the camera at the pelvis,
/// midway between the heels of `stance`, world frame): the footstep policy's footholds,
/// best first, until one is planned and passes the gates.
pub fn choose_step(
    analysis: &FootholdAnalysis,
    stance: &Stance,
    settings: Settings<'_>,
    planner: &dyn SwingPlanner,
    options: FootstepOptions,
) -> Chosen {
    let chose = Instant::now();
    let (swing, pelvis) = (stance.swing, stance.pelvis_y_m());
    let goals: Vec<Option<f64>> = match options.policy {
        Policy::Greedy => vec![None],
        Policy::Lookahead => {
            let ranked = Lookahead::new(analysis, settings.exo, pelvis, options.lookahead_steps)
                .with_landing_margin_m(options.landing_margin_m)
                .ranked(stance);
            if ranked.is_empty() {
                return Chosen {
                    step: Err(NoStep::NoAdmissibleStep {
                        side: swing,
                        drop_y_m: analysis.track(swing).drop_y_m,
                    }),
                    footstep_s: chose.elapsed().as_secs_f64(),
                };
            }
            ranked
                .iter()
                .take(MAX_FOOTHOLD_TRIES)
                .map(|g| Some(g - pelvis))
                .collect()
        }
    };
    let footstep_s = chose.elapsed().as_secs_f64();
    let mut planned = None;
    for goal in goals {
        let gait = GaitState {
            swing,
            support_heel_y_m: stance.support_heel_y_m - pelvis,
            goal_y_m: goal,
        };
        let p = plan_step(analysis, &gait, settings, planner);
        let done = matches!(p, Ok((Step::Planned(_) | Step::Blocked { .. }, _)));
        planned = Some(p);
        if done {
            break;
        }
    }
    let step = match planned {
        // Every policy yields at least one goal: this is the greedy frame's own foothold.
        None => Err(NoStep::NoAdmissibleStep {
            side: swing,
            drop_y_m: None,
        }),
        Some(Ok((Step::Planned(safe), _))) => Ok(safe),
        Some(Ok((Step::Blocked { verdict }, _))) => Err(NoStep::Blocked { side: swing, verdict }),
        Some(Ok((Step::Infeasible { error, .. }, _))) => Err(NoStep::Infeasible(error)),
        Some(Err(e)) => Err(NoStep::NotPosed(e)),
    };
    Chosen { step, footstep_s }
}
