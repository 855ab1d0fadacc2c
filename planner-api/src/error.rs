//! The crate's one error type.

/// Everything that can go wrong when validating parameters, building a problem,
/// planning a swing or solving the leg kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// A setting is out of its allowed range.
    #[error(transparent)]
    Setting(#[from] crate::SettingError),
    /// A swing problem (or one of its inputs) is malformed.
    #[error("invalid swing problem: `{field}` = {value}: {reason}")]
    InvalidProblem {
        /// The offending field.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is wrong with it.
        reason: String,
    },
    /// The problem has no solution under the constraints (proved, not merely not found).
    #[error("infeasible swing: {reason}")]
    Infeasible {
        /// Why no trajectory can exist.
        reason: String,
    },
    /// A search backend ran out of iterations without finding a feasible trajectory.
    #[error(
        "no feasible trajectory found in {iterations} iterations (best clearance {best_clearance_m:.4} m)"
    )]
    SearchExhausted {
        /// Iterations spent.
        iterations: u64,
        /// The best (largest) clearance found, negative when penetrating.
        best_clearance_m: f64,
    },
    /// The numerical solver stopped without a usable answer.
    #[error("solver {solver} failed with status {status}")]
    SolverFailed {
        /// Name of the solver.
        solver: String,
        /// The solver's own status, verbatim.
        status: String,
    },
    /// A backend produced a trajectory that the shared referee rejects.
    #[error("backend {backend} produced a trajectory the referee rejects: {reason}")]
    RefereeRejected {
        /// Backend name.
        backend: String,
        /// What the referee found.
        reason: String,
    },
    /// Every step found breaks a gate (DESIGN.md § Safe steps) even after re-planning.
    #[error("no safe step: {reason}")]
    Unsafe {
        /// The gate that refused the last candidate.
        gate: crate::safe_step::Gate,
        /// What failed: the joint or body part and the figure.
        reason: String,
    },
    /// A point the leg must reach is out of its reach.
    #[error(
        "{leg} leg cannot reach its foot at t = {t_s:.4} s: hip-to-foot distance {distance_m:.4} m outside [{reach_min_m:.4}, {reach_max_m:.4}] m"
    )]
    Unreachable {
        /// "swing" or "support".
        leg: &'static str,
        /// Time in the step.
        t_s: f64,
        /// Distance from the hip to the target point.
        distance_m: f64,
        /// Smallest reachable distance.
        reach_min_m: f64,
        /// Largest reachable distance.
        reach_max_m: f64,
    },
}

impl PlanError {
    pub(crate) fn problem(field: &'static str, value: f64, reason: impl Into<String>) -> Self {
        Self::InvalidProblem {
            field,
            value,
            reason: reason.into(),
        }
    }
}
