//! Algorithm 10 as an argmin `Solver`.

use std::sync::{Arc, Mutex};

use argmin::core::observers::Observe;
use argmin::core::{
    CostFunction, Error, IterState, KV, Problem, Solver, State, TerminationReason, TerminationStatus,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::Config;
use crate::cost::{Eval, SwingCost};

/// argmin's state for a search over `[mult, height_m]` with cost `−clearance`.
pub type SearchState = IterState<Vec<f64>, (), (), (), (), f64>;

impl CostFunction for SwingCost {
    type Param = Vec<f64>;
    type Output = f64;

    /// The variants' penalised cost (see [`SwingCost::penalised`]).
    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        match p.as_slice() {
            [mult, height] => Ok(self.penalised(*mult, *height, crate::SEARCH_SLACK_M)),
            _ => Err(argmin::argmin_error!(
                InvalidParameter,
                "expected [mult, height_m]"
            )),
        }
    }
}

/// The randomized search of algorithm 10: draw `(mult, height)` from Gaussians around the
/// best point so far; on every improvement of the score (the clearance) move the means
/// there and divide the sigmas; stop at the first candidate with score >= margin.
/// Candidates that break a limit are redrawn and counted, not evaluated.
pub struct ThesisSearch {
    rng: ChaCha8Rng,
    sigma_mult: f64,
    sigma_height_m: f64,
    initial_sigmas: (f64, f64),
    stall_reset: u64,
    since_improvement: u64,
    /// Times the sigmas were reset after a stall.
    pub resets: u64,
    shrink_mult: f64,
    shrink_height: f64,
    max_redraws: u64,
    /// The candidate to evaluate next.
    next: (f64, f64),
    best: Option<(f64, f64, f64)>,
    /// Limit-breaking draws so far.
    pub rejected: u64,
    found: bool,
}

impl ThesisSearch {
    /// A search starting at `(initial_mult, initial_height_m)`.
    pub fn new(config: &Config, initial_height_m: f64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            sigma_mult: config.sigma_mult,
            sigma_height_m: config.sigma_height_m,
            initial_sigmas: (config.sigma_mult, config.sigma_height_m),
            stall_reset: config.stall_reset_iterations,
            since_improvement: 0,
            resets: 0,
            shrink_mult: config.shrink_mult,
            shrink_height: config.shrink_height,
            max_redraws: config.max_redraws,
            next: (config.initial_mult, initial_height_m),
            best: None,
            rejected: 0,
            found: false,
        }
    }

    /// The best `(mult, height_m, clearance_m)` so far.
    pub fn best(&self) -> Option<(f64, f64, f64)> {
        self.best
    }

    fn draw(&mut self, cost: &SwingCost) -> Result<(f64, f64), Error> {
        let (mean_m, mean_h) = self.best.map_or(self.next, |b| (b.0, b.1));
        let nm = Normal::new(mean_m, self.sigma_mult)?;
        let nh = Normal::new(mean_h, self.sigma_height_m)?;
        for _ in 0..self.max_redraws {
            let cand = (nm.sample(&mut self.rng), nh.sample(&mut self.rng));
            if cost.evaluate(cand.0, cand.1) != Eval::Rejected {
                return Ok(cand);
            }
            self.rejected += 1;
        }
        Err(argmin::argmin_error!(
            PotentialBug,
            format!("{} consecutive draws broke a limit", self.max_redraws)
        ))
    }
}

impl Solver<SwingCost, SearchState> for ThesisSearch {
    fn name(&self) -> &str {
        "cfftg-thesis"
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<SwingCost>,
        state: SearchState,
    ) -> Result<(SearchState, Option<KV>), Error> {
        let (mult, height) = self.next;
        let eval = problem.problem("evaluate", |c| Ok(c.evaluate(mult, height)))?;
        let score = match eval {
            Eval::Scored { clearance_m } => clearance_m,
            // Only the initial point can be invalid (draws are filtered): redraw.
            Eval::Rejected => f64::NEG_INFINITY,
        };
        if self.best.is_none_or(|b| score > b.2) {
            self.best = Some((mult, height, score));
            self.sigma_mult /= self.shrink_mult;
            self.sigma_height_m /= self.shrink_height;
            self.since_improvement = 0;
        } else {
            self.since_improvement += 1;
            if self.stall_reset > 0 && self.since_improvement >= self.stall_reset {
                (self.sigma_mult, self.sigma_height_m) = self.initial_sigmas;
                self.since_improvement = 0;
                self.resets += 1;
            }
        }
        let margin = problem.problem("margin", |c| Ok(c.margin_m()))?;
        self.found = score >= margin;
        if !self.found {
            self.next = problem.problem("draw", |c| self.draw(c))?;
        }
        let state = state.param(vec![mult, height]).cost(-score);
        Ok((state, None))
    }

    fn terminate(&mut self, _state: &SearchState) -> TerminationStatus {
        if self.found {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

/// One entry of the best-so-far trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    /// Iteration.
    pub iteration: u64,
    /// Best `[mult, height_m]` so far.
    pub best_mult: f64,
    /// Best height so far (m).
    pub best_height_m: f64,
    /// Best clearance so far (m).
    pub best_clearance_m: f64,
}

/// An argmin observer recording the best-so-far trace of a search.
#[derive(Debug, Clone, Default)]
pub struct TraceObserver {
    /// The trace, shared with whoever reads it after the run.
    pub trace: Arc<Mutex<Vec<TracePoint>>>,
}

impl Observe<SearchState> for TraceObserver {
    fn observe_iter(&mut self, state: &SearchState, _kv: &KV) -> Result<(), Error> {
        if let Some(p) = state.get_best_param()
            && let [m, h] = p.as_slice()
            && let Ok(mut trace) = self.trace.lock()
        {
            trace.push(TracePoint {
                iteration: state.get_iter(),
                best_mult: *m,
                best_height_m: *h,
                best_clearance_m: -state.get_best_cost(),
            });
        }
        Ok(())
    }
}
