//! The thesis's collision-free foot trajectory generator (algorithm 10): a randomized
//! search over the peak time and height of a cubic swing, as a `planner_api::SwingPlanner`.
//!
//! The swing's height is MATLAB's `cubicpolytraj` through `{0, height, 0}` at
//! `{0, T/mult, T}`; its forward motion is the shared smoothstep with lift-off delay.
//! The search (thesis, or argmin's Nelder–Mead and particle swarm as variants) runs on
//! one cost ([`cost::SwingCost`]) whose clearance is exact and agrees with the referee.
//! Every constant is in [`Config`].
//!
//! It depends only on `planner-api`; it knows nothing of perception, other backends or
//! LCM.

pub mod config;
pub mod cost;
pub mod thesis;
pub mod variants;

use planner_api::Validate;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use argmin::core::{Executor, State};
use planner_api::{PlanError, PlanStats, PlanStatus, SwingPlan, SwingPlanner, SwingProblem};

pub use config::{Config, ConfigError, Method};

/// [`Config`]'s defaults as a TOML section body, every key commented: what
/// `exoplan config --print-default` prints under `[planner.random]`.
pub const DOCUMENTED_DEFAULTS: &str = include_str!("../default-config.toml");
use cost::{Eval, SwingCost};
use thesis::{ThesisSearch, TraceObserver, TracePoint};

/// Extra clearance the variants aim for above the margin, so that a simplex converging
/// onto the constraint from outside still lands feasible (m).
pub const SEARCH_SLACK_M: f64 = 1e-5;

/// The randomized CFFTG backend.
#[derive(Debug, Clone)]
pub struct RandomPlanner {
    config: Config,
    name: String,
}

/// A search's outcome before it becomes a plan.
struct Found {
    mult: f64,
    height_m: f64,
    iterations: u64,
    rejected: u64,
    extra: BTreeMap<String, f64>,
}

impl RandomPlanner {
    /// A planner with validated settings.
    pub fn new(config: Config) -> Result<Self, ConfigError> {
        config.validate()?;
        let name = match config.method {
            Method::Thesis => "random",
            Method::NelderMead => "nelder-mead",
            Method::ParticleSwarm => "particle-swarm",
        }
        .to_owned();
        Ok(Self { config, name })
    }

    /// The settings.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Runs algorithm 10 and returns its best-so-far trace along with the plan.
    pub fn plan_with_trace(&self, problem: &SwingProblem) -> Result<(SwingPlan, Vec<TracePoint>), PlanError> {
        let observer = TraceObserver::default();
        let trace = Arc::clone(&observer.trace);
        let plan = self.plan_inner(problem, Some(observer))?;
        let trace = trace.lock().map(|t| t.clone()).unwrap_or_default();
        Ok((plan, trace))
    }

    fn thesis(&self, cost: SwingCost, h0: f64, observer: Option<TraceObserver>) -> Result<Found, PlanError> {
        let solver = ThesisSearch::new(&self.config, h0);
        let mut exec = Executor::new(cost, solver)
            .configure(|s| s.max_iters(self.config.max_iterations))
            .timer(false);
        if let Some(obs) = observer {
            exec = exec.add_observer(obs, argmin::core::observers::ObserverMode::Always);
        }
        let res = exec.run().map_err(|e| solver_failed(&e))?;
        let iterations = res.state().get_iter();
        let solver = res.solver();
        let Some((mult, height_m, clearance)) = solver.best() else {
            return Err(solver_failed(&"no candidate evaluated"));
        };
        let margin = self.config.clearance_margin_m;
        if clearance < margin {
            return Err(PlanError::SearchExhausted {
                iterations,
                best_clearance_m: clearance,
            });
        }
        Ok(Found {
            mult,
            height_m,
            iterations,
            rejected: solver.rejected,
            extra: BTreeMap::from([("sigma_resets".to_owned(), solver.resets as f64)]),
        })
    }

    fn plan_inner(
        &self,
        problem: &SwingProblem,
        observer: Option<TraceObserver>,
    ) -> Result<SwingPlan, PlanError> {
        let started = Instant::now();
        problem.check_feasible()?;
        let cost = SwingCost::new(
            problem,
            self.config.clearance_margin_m,
            self.config.penalty_weight,
        )?;
        let h0 = problem.initial_height_m();
        let found = if cost.is_free() {
            // Thesis experiment (c): nothing to clear, the initial guess stands.
            Found {
                mult: self.config.initial_mult,
                height_m: h0,
                iterations: 1,
                rejected: 0,
                extra: BTreeMap::new(),
            }
        } else {
            match self.config.method {
                Method::Thesis => self.thesis(cost.clone(), h0, observer)?,
                Method::NelderMead | Method::ParticleSwarm => self.variant(cost.clone(), problem, h0)?,
            }
        };
        let curve = cost.curve(found.mult, found.height_m)?;
        let mut params = BTreeMap::new();
        params.insert("mult".to_owned(), found.mult);
        params.insert("height_m".to_owned(), found.height_m);
        params.insert("lift_off_delay".to_owned(), problem.timing().lift_off_delay);
        let stats = PlanStats {
            iterations: found.iterations,
            rejected_samples: found.rejected,
            solve_time_s: started.elapsed().as_secs_f64(),
            extra: found.extra,
        };
        SwingPlan::judged(
            &self.name,
            PlanStatus::Feasible,
            Arc::new(curve),
            problem,
            params,
            stats,
        )
    }

    fn variant(&self, cost: SwingCost, problem: &SwingProblem, h0: f64) -> Result<Found, PlanError> {
        let res = match self.config.method {
            Method::NelderMead => variants::nelder_mead(cost.clone(), &self.config, h0),
            _ => variants::particle_swarm(cost.clone(), &self.config, problem.max_step_height_m()),
        }
        .map_err(|e| solver_failed(&e))?;
        match cost.evaluate(res.mult, res.height_m) {
            Eval::Scored { clearance_m } if clearance_m >= self.config.clearance_margin_m => Ok(Found {
                mult: res.mult,
                height_m: res.height_m,
                iterations: res.iterations,
                rejected: 0,
                extra: BTreeMap::new(),
            }),
            Eval::Scored { clearance_m } => Err(PlanError::SearchExhausted {
                iterations: res.iterations,
                best_clearance_m: clearance_m,
            }),
            Eval::Rejected => Err(PlanError::SearchExhausted {
                iterations: res.iterations,
                best_clearance_m: f64::NEG_INFINITY,
            }),
        }
    }
}

fn solver_failed(e: &dyn std::fmt::Display) -> PlanError {
    PlanError::SolverFailed {
        solver: "argmin".to_owned(),
        status: e.to_string(),
    }
}

impl SwingPlanner for RandomPlanner {
    fn name(&self) -> &str {
        &self.name
    }

    fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan, PlanError> {
        self.plan_inner(problem, None)
    }
}
