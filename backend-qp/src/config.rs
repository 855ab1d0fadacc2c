//! The backend's settings.

use planner_api::Validate;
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

/// The family of the height curve z(τ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// One Bezier curve of degree `degree`.
    Bezier,
    /// The thesis's `cubicpolytraj`: cubic pieces between `waypoints` interior waypoints
    /// (the default: as safe as `bezier` on every suite, lower peaks, a third of the time).
    #[default]
    Cubic,
}

/// The waypoint velocities of the `cubic` shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Velocities {
    /// Zero at every waypoint (`cubicpolytraj`'s default; with one waypoint, the thesis's
    /// curve).
    Zero,
    /// Decision variables: a C¹ piecewise cubic.
    Free,
    /// Decision variables with a continuous acceleration: a C² cubic spline.
    #[default]
    Spline,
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
    /// faer's sparse LDLᵀ (with the `faer` feature of this crate).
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
    /// The family of z(τ).
    pub shape: Shape,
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
    /// A sub-interval is halved only when one of its ends lies more than this below its
    /// highest enlarged obstacle (m): at its ends, halving would lower the bound by at
    /// most this (a dip of f2 between two ends near its top is not looked for, as before
    /// with ends at its top). A perceived obstacle's top is not flat to the millimetre,
    /// and halving every sub-interval over it adds rows, not height to spare (0: halve at
    /// any difference).
    pub edge_tolerance_m: f64,
    /// Interior waypoints of the `cubic` shape.
    pub waypoints: usize,
    /// Their fractions of the swing, strictly increasing in (0, 1); empty: evenly spaced.
    /// One waypoint at `1 / mult` with zero velocities is the thesis's curve.
    pub waypoint_fractions: Vec<f64>,
    /// The waypoint velocities of the `cubic` shape.
    pub velocities: Velocities,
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
    /// Clarabel's Ruiz equilibration of the problem data. Off by default: the constraint
    /// rows are Bernstein coefficients in [0, 1] against heights in metres; measured
    /// without it, the interior point takes 10–12 iterations on the thesis suite instead
    /// of 12–17, and the 500 random scenes keep their statuses. (The cost matrix carries
    /// `2·T^(1−2r)`; a much longer or shorter step than the thesis's may want it on.)
    pub equilibrate: bool,
    /// Clarabel's iteration limit.
    pub max_iterations: u32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            shape: Shape::Cubic,
            degree: 10,
            zero_end_acceleration: false,
            subintervals: 16,
            bound_subintervals: 8,
            edge_refinements: 4,
            edge_tolerance_m: 0.005,
            waypoints: 9,
            waypoint_fractions: Vec::new(),
            velocities: Velocities::Spline,
            objective: Objective::Acceleration,
            peak_weight: 100.0,
            min_mid_swing_height_m: 0.05,
            clearance_margin_m: 0.0,
            delay: Delay::Fixed,
            delay_min: 0.0,
            delay_max: 0.6,
            linear_solver: LinearSolver::Qdldl,
            iterative_refinement: false,
            equilibrate: false,
            max_iterations: 200,
        }
    }
}

/// A setting out of range.
pub type ConfigError = planner_api::SettingError;

impl Validate for Config {
    const SECTION: &'static str = "planner.qp";

    /// Checks every setting; the error names it.
    fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, value: f64, expected| Err(Self::invalid(field, value, expected));
        if self.linear_solver == LinearSolver::Faer && !cfg!(feature = "faer") {
            return Err(Self::invalid(
                "linear_solver",
                "\"faer\"",
                "\"qdldl\" (this build has no faer: build backend-qp with its `faer` feature)",
            ));
        }
        let min_degree = if self.zero_end_acceleration { 7 } else { 5 };
        if !(min_degree..=20).contains(&self.degree) {
            return err(
                "degree",
                self.degree as f64,
                "in 5..=20 (7..=20 with zero_end_acceleration)",
            );
        }
        if self.shape == Shape::Cubic && self.zero_end_acceleration {
            return err(
                "zero_end_acceleration",
                1.0,
                "false with shape = \"cubic\" (a cubicpolytraj piece accelerates at its ends)",
            );
        }
        if !(1..=16).contains(&self.waypoints) {
            return err("waypoints", self.waypoints as f64, "in 1..=16");
        }
        let f = &self.waypoint_fractions;
        if !f.is_empty() && f.len() != self.waypoints {
            return err(
                "waypoint_fractions",
                f.len() as f64,
                "empty (evenly spaced) or one fraction per waypoint",
            );
        }
        if let Some(&bad) = f.iter().find(|v| !(v.is_finite() && **v > 0.0 && **v < 1.0)) {
            return err("waypoint_fractions", bad, "every fraction finite and in (0, 1)");
        }
        // With lift-off and touch-down, every piece at least MIN_PIECE long.
        let ends: Vec<f64> = std::iter::once(0.0)
            .chain(f.iter().copied())
            .chain([1.0])
            .collect();
        if let Some(w) = ends.windows(2).find(|w| w[1] - w[0] < MIN_PIECE) {
            let bad = if w[1] == 1.0 { w[0] } else { w[1] };
            return err(
                "waypoint_fractions",
                bad,
                "strictly increasing, at least 0.01 apart and from lift-off and touch-down",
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
        if !(self.edge_tolerance_m.is_finite() && (0.0..=0.05).contains(&self.edge_tolerance_m)) {
            return err(
                "edge_tolerance_m",
                self.edge_tolerance_m,
                "finite and in [0, 0.05]",
            );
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

/// The delay search's range, in the words of its errors: the lift-off delay's one bound,
/// [`planner_api::MAX_LIFT_OFF_DELAY`] (a test keeps the figure equal to it).
const DELAY_MIN_RANGE: &str = "in [0, 0.9), the range of [exo] lift_off_delay";
const DELAY_MAX_RANGE: &str = "above delay_min and at most 0.9, the bound of [exo] lift_off_delay";

/// Shortest piece of the `cubic` shape, as a fraction of the swing.
const MIN_PIECE: f64 = 0.01;

impl Config {
    /// The `cubic` shape's waypoint fractions: as configured, or evenly spaced.
    pub fn waypoint_fractions(&self) -> Vec<f64> {
        if self.waypoint_fractions.is_empty() {
            let n = self.waypoints;
            (1..=n).map(|k| k as f64 / (n + 1) as f64).collect()
        } else {
            self.waypoint_fractions.clone()
        }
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
        // The Bezier may pin its end accelerations; the cubic may not.
        let bezier = Config {
            shape: Shape::Bezier,
            zero_end_acceleration: true,
            ..Config::default()
        };
        bezier.validate().unwrap();
        let c: Config =
            toml::from_str("shape = \"cubic\"\nwaypoints = 2\nwaypoint_fractions = [0.3, 0.6]").unwrap();
        c.validate().unwrap();
        assert_eq!(c.waypoint_fractions(), [0.3, 0.6]);
        assert_eq!(Config::default().waypoint_fractions().len(), 9);
        let e = toml::from_str::<Config>("shape = \"quintic\"").unwrap_err();
        assert!(e.to_string().contains("bezier"), "{e}");
        let e = toml::from_str::<Config>("degre = 9").unwrap_err();
        assert!(e.to_string().contains("degre"), "{e}");
        let e = toml::from_str::<Config>("linear_solver = \"mkl\"").unwrap_err();
        assert!(e.to_string().contains("qdldl"), "{e}");
        let c: Config = toml::from_str("delay = \"optimize\"\nlinear_solver = \"faer\"").unwrap();
        assert_eq!((c.delay, c.linear_solver), (Delay::Optimize, LinearSolver::Faer));
        // A build without faer refuses it by name, saying how to get it.
        match cfg!(feature = "faer") {
            true => c.validate().unwrap(),
            false => {
                let e = c.validate().unwrap_err();
                assert!(
                    e.key == "linear_solver" && e.expected.contains("`faer` feature"),
                    "{e}"
                );
            }
        }
    }

    #[test]
    fn bad_values_are_named() {
        type Edit = fn(&mut Config);
        let cases: [(&str, Edit); 12] = [
            ("degree", |c| c.degree = 3),
            ("zero_end_acceleration", |c| c.zero_end_acceleration = true),
            ("waypoints", |c| c.waypoints = 0),
            ("waypoint_fractions", |c| c.waypoint_fractions = vec![0.5]),
            ("waypoint_fractions", |c| {
                c.waypoints = 2;
                c.waypoint_fractions = vec![0.6, 0.6];
            }),
            ("waypoint_fractions", |c| {
                c.waypoints = 1;
                c.waypoint_fractions = vec![0.995];
            }),
            ("subintervals", |c| c.subintervals = 1),
            ("peak_weight", |c| c.peak_weight = f64::NAN),
            ("delay_max", |c| c.delay_max = 0.0),
            ("clearance_margin_m", |c| c.clearance_margin_m = -1.0),
            ("edge_tolerance_m", |c| c.edge_tolerance_m = f64::NAN),
            ("edge_tolerance_m", |c| c.edge_tolerance_m = 0.06),
        ];
        for (field, edit) in cases {
            let mut c = Config::default();
            edit(&mut c);
            assert_eq!(c.validate().unwrap_err().key, field);
        }
    }
}
