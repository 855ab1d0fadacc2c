//! The backend's settings.

use serde::{Deserialize, Serialize};

/// What the QP minimises besides the peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// ∫ z̈² dt.
    #[default]
    Acceleration,
    /// ∫ z⃛² dt.
    Jerk,
}

/// How the lift-off delay is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Delay {
    /// The problem's (the shared swing timing).
    #[default]
    Fixed,
    /// Golden-section search (argmin) over `delay_range` for the lowest objective.
    Optimize,
}

/// Clarabel's direct linear solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolver {
    /// QDLDL (Clarabel's default).
    #[default]
    Qdldl,
    /// faer's sparse LDLᵀ.
    Faer,
}

impl LinearSolver {
    /// Clarabel's name for it.
    pub fn clarabel_name(self) -> &'static str {
        match self {
            LinearSolver::Qdldl => "qdldl",
            LinearSolver::Faer => "faer",
        }
    }
}

/// Settings of the QP backend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Degree of the Bezier curve z(τ) (control points = degree + 1).
    pub degree: usize,
    /// Also pin z̈ = 0 at lift-off and touch-down.
    pub zero_end_acceleration: bool,
    /// Uniform sub-intervals of the swing for the convex-hull clearance certificate.
    pub subintervals: usize,
    /// Uniform sub-intervals on which floor and peak bounds are certified.
    pub bound_subintervals: usize,
    /// Halvings of a sub-interval that straddles an edge of the enlarged obstacle.
    pub edge_refinements: u32,
    /// Smoothness term.
    pub objective: Objective,
    /// Weight of the peak height in the objective (per m, in the objective's units).
    pub peak_weight: f64,
    /// Least height of the centroid at mid-swing (m), so that even a free step lifts the
    /// foot off the floor.
    pub min_mid_swing_height_m: f64,
    /// Clearance the curve keeps above the enlarged obstacle (m).
    pub clearance_margin_m: f64,
    /// The lift-off delay: fixed or optimised.
    pub delay: Delay,
    /// Search range of the delay when optimised.
    pub delay_min: f64,
    /// Search range of the delay when optimised.
    pub delay_max: f64,
    /// Clarabel's linear solver.
    pub linear_solver: LinearSolver,
    /// Clarabel's iterative refinement of each KKT solve. Off by default: it halves the
    /// solve time, and the constraints' slack (1 µm) absorbs the lost accuracy.
    pub iterative_refinement: bool,
    /// Clarabel's iteration limit.
    pub max_iterations: u32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            degree: 10,
            zero_end_acceleration: false,
            subintervals: 16,
            bound_subintervals: 8,
            edge_refinements: 4,
            objective: Objective::Acceleration,
            peak_weight: 100.0,
            min_mid_swing_height_m: 0.05,
            clearance_margin_m: 0.0,
            delay: Delay::Fixed,
            delay_min: 0.0,
            delay_max: 0.6,
            linear_solver: LinearSolver::Qdldl,
            iterative_refinement: false,
            max_iterations: 200,
        }
    }
}

/// A setting out of range.
pub type ConfigError = planner_api::SettingError;

/// The delay search's range, in the words of its errors: the lift-off delay's one bound,
/// [`planner_api::MAX_LIFT_OFF_DELAY`] (a test keeps the figure equal to it).
const DELAY_MIN_RANGE: &str = "in [0, 0.9), the range of [exo] lift_off_delay";
const DELAY_MAX_RANGE: &str = "above delay_min and at most 0.9, the bound of [exo] lift_off_delay";

impl Config {
    /// Checks every setting; the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, value: f64, expected| {
            Err(ConfigError {
                backend: "backend-qp",
                field,
                value,
                expected,
            })
        };
        let min_degree = if self.zero_end_acceleration { 7 } else { 5 };
        if !(min_degree..=20).contains(&self.degree) {
            return err(
                "degree",
                self.degree as f64,
                "in 5..=20 (7..=20 with zero_end_acceleration)",
            );
        }
        if !(4..=512).contains(&self.subintervals) {
            return err("subintervals", self.subintervals as f64, "in 4..=512");
        }
        if !(1..=64).contains(&self.bound_subintervals) {
            return err("bound_subintervals", self.bound_subintervals as f64, "in 1..=64");
        }
        if self.edge_refinements > 10 {
            return err("edge_refinements", f64::from(self.edge_refinements), "at most 10");
        }
        if !(self.peak_weight.is_finite() && self.peak_weight >= 0.0) {
            return err("peak_weight", self.peak_weight, "finite and >= 0");
        }
        if !(self.clearance_margin_m.is_finite() && self.clearance_margin_m >= 0.0) {
            return err("clearance_margin_m", self.clearance_margin_m, "finite and >= 0");
        }
        if !(self.min_mid_swing_height_m.is_finite() && self.min_mid_swing_height_m >= 0.0) {
            return err(
                "min_mid_swing_height_m",
                self.min_mid_swing_height_m,
                "finite and >= 0",
            );
        }
        let max = planner_api::MAX_LIFT_OFF_DELAY;
        if !(0.0..max).contains(&self.delay_min) {
            return err("delay_min", self.delay_min, DELAY_MIN_RANGE);
        }
        if !(self.delay_max > self.delay_min && self.delay_max <= max) {
            return err("delay_max", self.delay_max, DELAY_MAX_RANGE);
        }
        if self.max_iterations == 0 {
            return err("max_iterations", 0.0, ">= 1");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_delay_range_is_the_lift_off_delay_bound() {
        let max = planner_api::MAX_LIFT_OFF_DELAY;
        assert!(DELAY_MIN_RANGE.contains(&format!("[0, {max})")));
        assert!(DELAY_MAX_RANGE.contains(&format!("at most {max}")));
        let at_bound = Config {
            delay_max: max,
            ..Config::default()
        };
        at_bound.validate().unwrap();
        let beyond = Config {
            delay_max: max + 0.01,
            ..Config::default()
        };
        assert!(beyond.validate().unwrap_err().to_string().contains("delay_max"));
        // The problem takes exactly the delays [exo] allows.
        planner_api::check_lift_off_delay(max).unwrap();
        assert!(planner_api::check_lift_off_delay(max + 1e-9).is_err());
    }

    #[test]
    fn defaults_validate_and_typos_are_named() {
        Config::default().validate().unwrap();
        let e = toml::from_str::<Config>("degre = 9").unwrap_err();
        assert!(e.to_string().contains("degre"), "{e}");
        let e = toml::from_str::<Config>("linear_solver = \"mkl\"").unwrap_err();
        assert!(e.to_string().contains("qdldl"), "{e}");
        let c: Config = toml::from_str("delay = \"optimize\"\nlinear_solver = \"faer\"").unwrap();
        assert_eq!((c.delay, c.linear_solver), (Delay::Optimize, LinearSolver::Faer));
    }

    #[test]
    fn bad_values_are_named() {
        type Edit = fn(&mut Config);
        let cases: [(&str, Edit); 5] = [
            ("degree", |c| c.degree = 3),
            ("subintervals", |c| c.subintervals = 1),
            ("peak_weight", |c| c.peak_weight = f64::NAN),
            ("delay_max", |c| c.delay_max = 0.0),
            ("clearance_margin_m", |c| c.clearance_margin_m = -1.0),
        ];
        for (field, edit) in cases {
            let mut c = Config::default();
            edit(&mut c);
            assert_eq!(c.validate().unwrap_err().field, field);
        }
    }
}
