//! The VALOR baseline the thesis compares against (§4): the standard gait pattern scaled by
//! step length and height only. The foot follows the shared forward timing, and its height
//! is one fixed cubic shape — `cubicpolytraj` through 0, the peak and 0, the peak where the
//! foot is at mid-step (halfway from lift-off to touch-down) — whose peak is the lowest
//! that carries it over the enlarged obstacle. No other parameter moves, so an obstacle
//! near the start or the goal needs a tall step or none at all: that is what the thesis's
//! search over the peak's time claims to improve on.
//!
//! A backend exoplan's own source does not know: `main.rs` registers it.

use std::time::Instant;

use backend_qp::{Certified, ThesisConfig, ThesisOptimum};
use planner_api::{PlanError, PlanStatus, SwingPlan, SwingPlanner, SwingProblem};
use serde::{Deserialize, Serialize};

/// `[planner.valor]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValorSettings {
    /// Clearance kept above the enlarged obstacle (m).
    pub clearance_margin_m: f64,
    /// Samples of the swing at which the lowest peak is computed.
    pub samples: usize,
}

impl Default for ValorSettings {
    fn default() -> Self {
        Self {
            clearance_margin_m: 0.0,
            samples: 2000,
        }
    }
}

/// The commented defaults `config --print-default` shows under `[planner.valor]`.
pub const DOCUMENTED_DEFAULTS: &str = "\
# Clearance kept above the enlarged obstacle (m).
clearance_margin_m = 0.0
# Samples of the swing at which the lowest peak is computed.
samples = 2000
";

/// VALOR's fixed-shape swing.
#[derive(Debug, Clone)]
pub struct Valor {
    settings: ValorSettings,
    family: ThesisOptimum,
}

impl Valor {
    /// The backend with `settings`; a negative or non-finite margin, or fewer than 10
    /// samples, is refused by name.
    pub fn new(settings: ValorSettings) -> Result<Self, String> {
        let m = settings.clearance_margin_m;
        if !(m.is_finite() && m >= 0.0) {
            return Err(format!("`clearance_margin_m` = {m} must be finite and >= 0"));
        }
        if settings.samples < 10 {
            return Err(format!("`samples` = {} must be at least 10", settings.samples));
        }
        let family = ThesisOptimum::new(ThesisConfig {
            clearance_margin_m: settings.clearance_margin_m,
            samples: settings.samples,
            ..ThesisConfig::default()
        })
        .map_err(|e| e.to_string())?;
        Ok(Self { settings, family })
    }
}

impl SwingPlanner for Valor {
    fn name(&self) -> &str {
        "valor"
    }

    fn plan(&self, problem: &SwingProblem) -> planner_api::Result<SwingPlan> {
        let started = Instant::now();
        problem.check_feasible()?;
        let y = problem.y_trajectory()?;
        let duration_s = y.duration_s();
        let mid_y_m = (problem.start_y_m() + problem.goal_y_m()) / 2.0;
        let mult = match y.time_at(mid_y_m) {
            Some(t) if t > 0.0 => duration_s / t,
            _ => 2.0,
        };
        // exoplan's pieces of the thesis's family: the lowest clearing peak at this mult
        // (the height is the peak times a unit shape, so each instant bounds it), and the
        // referee's certificate.
        let peak_m = self
            .family
            .lowest_peak_m(problem, &y, mult)
            .max(problem.initial_height_m());
        let certified = Certified {
            backend: "valor",
            status: PlanStatus::Feasible,
            margin_m: self.settings.clearance_margin_m,
            iterations: 1,
            started,
        };
        certified.plan(problem, &y, mult, peak_m).map_err(|e| match e {
            PlanError::Infeasible { reason } => PlanError::Infeasible {
                reason: format!("VALOR's fixed cubic (peak at mid-step, y = {mid_y_m:.3} m): {reason}"),
            },
            other => other,
        })
    }
}

/// The registry entry: `--backend valor`, settings in `[planner.valor]`.
pub fn backend() -> exoplan::Backend {
    exoplan::Backend::new(
        "valor",
        "VALOR's baseline: a fixed mid-step cubic scaled by step length and height",
        |s: ValorSettings| Valor::new(s).map(|v| Box::new(v) as Box<dyn SwingPlanner>),
    )
    .documented(DOCUMENTED_DEFAULTS)
}
