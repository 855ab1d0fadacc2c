//! The VALOR baseline the thesis compares against (§4): the standard gait pattern scaled by
//! step length and height only. The foot follows the shared forward timing, and its height
//! is one fixed cubic shape — `cubicpolytraj` through 0, the peak and 0, the peak where the
//! foot is at mid-step (halfway from lift-off to touch-down) — whose peak is the lowest
//! that carries it over the enlarged obstacle. No other parameter moves, so an obstacle
//! near the start or the goal needs a tall step or none at all: that is what the thesis's
//! search over the peak's time claims to improve on.
//!
//! A backend exoplan's own source does not know: `main.rs` registers it.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use planner_api::traj::PolySwing;
use planner_api::{PlanError, PlanStats, PlanStatus, SwingCurve, SwingPlan, SwingPlanner, SwingProblem};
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
        Ok(Self { settings })
    }
}

/// The peak is raised by this much when the referee, judging between the samples, finds
/// the curve short of the obstacle or of the margin (m).
const RAISE_M: f64 = 0.001;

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
        // The height is the peak times the unit shape, so each instant over the obstacle
        // bounds the peak from below: peak >= (f2(y(t)) + margin) / unit(t).
        let unit = PolySwing::thesis(y.clone(), mult, 1.0)?;
        let n = self.settings.samples;
        let margin = self.settings.clearance_margin_m;
        let mut peak_m = problem.initial_height_m();
        for i in 1..n {
            let s = unit.state(duration_s * i as f64 / n as f64);
            if let Some(f2) = problem.enlarged().height_at(s.y_m) {
                peak_m = peak_m.max((f2 + margin) / s.z_m);
            }
        }
        let mut iterations = 0;
        loop {
            iterations += 1;
            if peak_m > problem.max_step_height_m() {
                return Err(PlanError::Infeasible {
                    reason: format!(
                        "VALOR's fixed cubic (peak at mid-step, y = {mid_y_m:.3} m) needs a {peak_m:.4} m peak to clear the enlarged obstacle, \
                         above the max step height {:.4} m",
                        problem.max_step_height_m()
                    ),
                });
            }
            let curve: Arc<dyn SwingCurve> = Arc::new(PolySwing::thesis(y.clone(), mult, peak_m)?);
            let stats = PlanStats {
                iterations,
                solve_time_s: started.elapsed().as_secs_f64(),
                ..PlanStats::default()
            };
            let params = BTreeMap::from([("mult".to_owned(), mult), ("height_m".to_owned(), peak_m)]);
            match SwingPlan::judged("valor", PlanStatus::Feasible, curve, problem, params, stats) {
                Err(PlanError::RefereeRejected { .. }) => peak_m += RAISE_M,
                // The referee, judging between the samples, finds less than the margin.
                Ok(plan) if plan.clearance.min_clearance_m.is_some_and(|c| c < margin) => peak_m += RAISE_M,
                other => return other,
            }
        }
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
