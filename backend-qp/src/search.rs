//! The backend's one 1-D search: argmin's golden-section search over a closure, used for
//! the lift-off delay (`qp`) and for the thesis curve's `mult` (`qp-thesis`).

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::goldensectionsearch::GoldenSectionSearch;
use planner_api::PlanError;

struct Closure<'a>(&'a dyn Fn(f64) -> f64);

impl CostFunction for Closure<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, x: &f64) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(*x))
    }
}

/// The minimiser of `cost` on `[lo, hi]` from `start` (clamped into it), to `tolerance`,
/// in at most `max_iters` iterations, and the iterations taken; `start` when the search
/// found nothing better.
pub fn golden_section(
    cost: &dyn Fn(f64) -> f64,
    (lo, hi): (f64, f64),
    start: f64,
    tolerance: f64,
    max_iters: u64,
) -> Result<(f64, u64), PlanError> {
    let failed = |e: &dyn std::fmt::Display| PlanError::SolverFailed {
        solver: "golden-section".into(),
        status: e.to_string(),
    };
    let solver = GoldenSectionSearch::new(lo, hi)
        .and_then(|s| s.with_tolerance(tolerance))
        .map_err(|e| failed(&e))?;
    let res = Executor::new(Closure(cost), solver)
        .configure(|s| s.param(start.clamp(lo, hi)).max_iters(max_iters))
        .timer(false)
        .run()
        .map_err(|e| failed(&e))?;
    let state = res.state();
    Ok((state.get_best_param().copied().unwrap_or(start), state.get_iter()))
}
