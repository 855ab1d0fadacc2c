//! The thesis's own trajectory family solved exactly: `qp-thesis`. The thesis's curve is
//! `cubicpolytraj` through {0, h, 0} at {0, T/mult, T} with zero waypoint velocities, so
//! the height is `h · u_mult(t)`, linear in `h`: for each `mult` the clearance constraints
//! `h · u_mult(t) ≥ f2(y(t)) + margin` are linear in `h`, and the lowest clearing peak is
//! their largest bound. An outer search over `mult` — a grid over the range algorithm 10
//! draws from, refined by argmin's golden-section search around the best grid point —
//! gives the lowest-peak trajectory of the family; the referee certifies it densely (the
//! peak is raised in 0.1 mm steps until it agrees). This is what algorithm 10's random
//! search is measured against: its optimality gap.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use planner_api::traj::{CubicPolyTraj, PolySwing};
use planner_api::{
    PlanError, PlanStats, PlanStatus, SwingCurve, SwingPlan, SwingPlanner, SwingProblem, Validate,
};
use serde::{Deserialize, Serialize};

use crate::ConfigError;

/// `[planner.qp-thesis]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisConfig {
    /// Clearance kept above the enlarged obstacle (m).
    pub clearance_margin_m: f64,
    /// Smallest `mult` searched (the peak at `duration / mult`; > 1).
    pub mult_min: f64,
    /// Largest `mult` searched.
    pub mult_max: f64,
    /// Grid points over [mult_min, mult_max] before the golden-section refinement.
    pub grid: usize,
    /// Instants of the swing at which each `mult`'s lowest peak is computed.
    pub samples: usize,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        Self {
            clearance_margin_m: 0.0,
            mult_min: 1.05,
            mult_max: 10.0,
            grid: 200,
            samples: 2000,
        }
    }
}

/// [`ThesisConfig`]'s defaults, every key commented.
pub const THESIS_DOCUMENTED_DEFAULTS: &str = "\
# Clearance kept above the enlarged obstacle (m).
clearance_margin_m = 0.0
# Smallest mult searched (the peak at duration / mult; > 1).
mult_min = 1.05
# Largest mult searched.
mult_max = 10.0
# Grid points over [mult_min, mult_max] before the golden-section refinement.
grid = 200
# Instants of the swing at which each mult's lowest peak is computed.
samples = 2000
";

impl Validate for ThesisConfig {
    const SECTION: &'static str = "planner.qp-thesis";

    /// Checks every value; the error names the key.
    fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, value: f64, expected| Err(Self::invalid(field, value, expected));
        let m = self.clearance_margin_m;
        if !(m.is_finite() && m >= 0.0) {
            return err("clearance_margin_m", m, "finite and >= 0");
        }
        if !(self.mult_min.is_finite() && self.mult_min > 1.0) {
            return err("mult_min", self.mult_min, "finite and > 1");
        }
        if !(self.mult_max.is_finite() && self.mult_max > self.mult_min && self.mult_max <= 100.0) {
            return err("mult_max", self.mult_max, "above mult_min and at most 100");
        }
        if self.grid < 3 {
            return err("grid", self.grid as f64, ">= 3");
        }
        if self.samples < 10 {
            return err("samples", self.samples as f64, ">= 10");
        }
        Ok(())
    }
}

/// The exact optimum of the thesis's family.
#[derive(Debug, Clone)]
pub struct ThesisOptimum {
    config: ThesisConfig,
}

/// The referee finds the curve short of the margin between samples: raise it this much (m).
const RAISE_M: f64 = 1e-4;

impl ThesisOptimum {
    /// The planner with validated settings.
    pub fn new(config: ThesisConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The lowest peak of the family at `mult` whose curve clears f2 by the margin at the
    /// sampled instants (∞ where no peak can: an instant over f2 with the unit curve at 0).
    pub fn lowest_peak_m(&self, problem: &SwingProblem, y: &CubicPolyTraj, mult: f64) -> f64 {
        let Ok(unit) = PolySwing::thesis(y.clone(), mult, 1.0) else {
            return f64::INFINITY;
        };
        let (n, duration) = (self.config.samples, y.duration_s());
        let mut peak: f64 = 0.0;
        for i in 1..n {
            let s = unit.state(duration * i as f64 / n as f64);
            if let Some(f2) = problem.enlarged().height_at(s.y_m) {
                peak = peak.max((f2 + self.config.clearance_margin_m) / s.z_m);
            }
        }
        peak
    }

    /// The `mult` with the lowest peak: the grid's best, refined between its neighbours.
    fn best_mult(&self, problem: &SwingProblem, y: &CubicPolyTraj) -> Result<(f64, f64, u64), PlanError> {
        let c = &self.config;
        let (lo, hi) = (c.mult_min.ln(), c.mult_max.ln());
        let grid: Vec<f64> = (0..c.grid)
            .map(|k| (lo + (hi - lo) * k as f64 / (c.grid - 1) as f64).exp())
            .collect();
        let peaks: Vec<f64> = grid.iter().map(|&m| self.lowest_peak_m(problem, y, m)).collect();
        let best = (0..grid.len())
            .min_by(|&a, &b| peaks[a].total_cmp(&peaks[b]))
            .unwrap_or(0);
        let (a, b) = (grid[best.saturating_sub(1)], grid[(best + 1).min(grid.len() - 1)]);
        let cost = |m: f64| self.lowest_peak_m(problem, y, m).min(1e9);
        let (refined, iterations) = crate::search::golden_section(&cost, (a, b), grid[best], 1e-4, 60)?;
        let refined_peak = self.lowest_peak_m(problem, y, refined);
        // Golden section assumes one minimum between the neighbours; keep the grid's point
        // when the refinement found worse.
        Ok(if refined_peak <= peaks[best] {
            (refined, refined_peak, iterations)
        } else {
            (grid[best], peaks[best], iterations)
        })
    }
}

impl SwingPlanner for ThesisOptimum {
    fn name(&self) -> &str {
        "qp-thesis"
    }

    fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan, PlanError> {
        let started = Instant::now();
        problem.check_feasible()?;
        let y = problem.y_trajectory()?;
        let (mult, peak_m, iterations) = if problem.is_free() {
            // No obstacle: algorithm 10's first candidate, accepted at once.
            (2.0, problem.initial_height_m(), 0)
        } else {
            self.best_mult(problem, &y)?
        };
        let certified = Certified {
            backend: "qp-thesis",
            status: PlanStatus::Optimal,
            margin_m: self.config.clearance_margin_m,
            iterations,
            started,
        };
        certified.plan(problem, &y, mult, peak_m)
    }
}

/// The thesis's curve at `(mult, peak)` as a plan the referee certifies: the peak is raised
/// by 0.1 mm until the dense referee finds the curve clear of f2 by the margin, and a peak
/// above the max step height is `Infeasible`. Shared by every planner of this family
/// (`qp-thesis`, and a baseline with a fixed `mult` such as the VALOR example).
#[derive(Debug, Clone, Copy)]
pub struct Certified<'a> {
    /// The backend's name in the plan.
    pub backend: &'a str,
    /// The status of a certified plan.
    pub status: PlanStatus,
    /// The clearance to keep above f2 (m).
    pub margin_m: f64,
    /// The search's iterations, for the stats.
    pub iterations: u64,
    /// When planning started, for the stats.
    pub started: Instant,
}

impl Certified<'_> {
    /// The certified plan from `peak_m` up, or why there is none.
    pub fn plan(
        &self,
        problem: &SwingProblem,
        y: &CubicPolyTraj,
        mult: f64,
        mut peak_m: f64,
    ) -> Result<SwingPlan, PlanError> {
        loop {
            if peak_m.is_nan() || peak_m > problem.max_step_height_m() {
                return Err(PlanError::Infeasible {
                    reason: format!(
                        "{}: the thesis's curve with mult = {mult:.3} needs a {peak_m:.4} m peak to clear the \
                         enlarged obstacle, above the max step height {:.4} m",
                        self.backend,
                        problem.max_step_height_m()
                    ),
                });
            }
            let curve: Arc<dyn SwingCurve> = Arc::new(PolySwing::thesis(y.clone(), mult, peak_m)?);
            let stats = PlanStats {
                iterations: self.iterations,
                solve_time_s: self.started.elapsed().as_secs_f64(),
                ..PlanStats::default()
            };
            let params = BTreeMap::from([("mult".to_owned(), mult), ("height_m".to_owned(), peak_m)]);
            match SwingPlan::judged(self.backend, self.status, curve, problem, params, stats) {
                Err(PlanError::RefereeRejected { .. }) => peak_m += RAISE_M,
                Ok(plan)
                    if plan
                        .clearance()
                        .min_clearance_m
                        .is_some_and(|c| c < self.margin_m) =>
                {
                    peak_m += RAISE_M
                }
                other => return other,
            }
        }
    }
}
