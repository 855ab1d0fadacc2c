//! Plans, their status, and the trait every backend implements.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Serialize;

use crate::referee::{self, Clearance};
use crate::{PlanError, Result, SwingCurve, SwingProblem, SwingState};

/// How good a returned plan is. Failures are [`PlanError`]s, not statuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum PlanStatus {
    /// A solver certified the plan optimal for its objective.
    Optimal,
    /// The plan meets every constraint; no optimality is claimed (a search stopped at the
    /// first feasible point).
    Feasible,
    /// The solver stopped at reduced accuracy; the referee accepted the plan all the same.
    Approximate,
}

impl PlanStatus {
    /// Its name in reports, studies and messages: `optimal`, `feasible`, `approximate`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStatus::Optimal => "optimal",
            PlanStatus::Feasible => "feasible",
            PlanStatus::Approximate => "approximate",
        }
    }
}

impl std::fmt::Display for PlanStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What it took to plan.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PlanStats {
    /// Iterations of the backend's main loop.
    pub iterations: u64,
    /// Candidates rejected for breaking a limit (searches only).
    pub rejected_samples: u64,
    /// Wall time of `plan` (s).
    pub solve_time_s: f64,
    /// Backend-specific figures, by name.
    pub extra: BTreeMap<String, f64>,
}

/// A swing trajectory: the backend's continuous curve and its samples.
#[derive(Debug, Clone)]
pub struct SwingTrajectory {
    curve: Arc<dyn SwingCurve>,
    samples: Vec<SwingState>,
}

impl SwingTrajectory {
    /// Samples `curve` at `n >= 2` evenly spaced instants from lift-off to touch-down.
    pub fn sample(curve: Arc<dyn SwingCurve>, n: usize) -> Self {
        let n = n.max(2);
        let duration = curve.duration_s();
        let samples = (0..n)
            .map(|i| curve.state(duration * i as f64 / (n - 1) as f64))
            .collect();
        Self { curve, samples }
    }

    /// The continuous curve.
    pub fn curve(&self) -> &dyn SwingCurve {
        self.curve.as_ref()
    }

    /// A shared handle to the curve.
    pub fn curve_arc(&self) -> Arc<dyn SwingCurve> {
        Arc::clone(&self.curve)
    }

    /// The samples (t, y, z, vy, vz, ay, az, jy, jz).
    pub fn samples(&self) -> &[SwingState] {
        &self.samples
    }
}

/// Samples per plan by default (10 ms over a 1 s swing).
pub const DEFAULT_SAMPLES: usize = 101;

/// The answer of a backend to a [`SwingProblem`].
#[derive(Debug, Clone)]
pub struct SwingPlan {
    backend: String,
    status: PlanStatus,
    trajectory: SwingTrajectory,
    clearance: Clearance,
    params: BTreeMap<String, f64>,
    stats: PlanStats,
}

impl SwingPlan {
    /// The one way a backend returns a plan: the referee judges `curve` for `problem`, and
    /// a trajectory it rejects becomes [`PlanError::RefereeRejected`], never a plan.
    pub fn judged(
        backend: &str,
        status: PlanStatus,
        curve: Arc<dyn SwingCurve>,
        problem: &SwingProblem,
        params: BTreeMap<String, f64>,
        stats: PlanStats,
    ) -> Result<Self> {
        let clearance = referee::judge(curve.as_ref(), problem);
        if let Some(reason) = clearance.rejection(problem) {
            return Err(PlanError::RefereeRejected {
                backend: backend.to_owned(),
                reason,
            });
        }
        Ok(Self {
            backend: backend.to_owned(),
            status,
            trajectory: SwingTrajectory::sample(curve, DEFAULT_SAMPLES),
            clearance,
            params,
            stats,
        })
    }

    /// A plan of `curve` that bypasses the referee's verdict, for the gates' tests of what
    /// a wrong plan would do.
    #[cfg(test)]
    pub(crate) fn unjudged(curve: &crate::traj::PolySwing, problem: &SwingProblem) -> Self {
        Self {
            backend: "test".into(),
            status: PlanStatus::Feasible,
            clearance: referee::judge(curve, problem),
            trajectory: SwingTrajectory::sample(Arc::new(curve.clone()), DEFAULT_SAMPLES),
            params: BTreeMap::new(),
            stats: PlanStats::default(),
        }
    }

    /// Highest centroid height (m).
    pub fn peak_height_m(&self) -> f64 {
        self.clearance.peak_z_m
    }

    /// Name of the backend that planned it.
    pub fn backend(&self) -> &str {
        &self.backend
    }

    /// How good it is.
    pub fn status(&self) -> PlanStatus {
        self.status
    }

    /// The trajectory.
    pub fn trajectory(&self) -> &SwingTrajectory {
        &self.trajectory
    }

    /// The referee's judgement.
    pub fn clearance(&self) -> &Clearance {
        &self.clearance
    }

    /// The backend's parameters of the result (e.g. `mult`, `height_m`).
    pub fn params(&self) -> &BTreeMap<String, f64> {
        &self.params
    }

    /// Iterations and time.
    pub fn stats(&self) -> &PlanStats {
        &self.stats
    }
}

/// A swing trajectory planner. Backends hold their own settings and are shared across
/// threads; `plan` must be deterministic for the same problem and settings.
pub trait SwingPlanner: Send + Sync {
    /// The backend's name as the config spells it.
    fn name(&self) -> &str;

    /// Plans a swing, or says why there is none.
    fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan>;
}
