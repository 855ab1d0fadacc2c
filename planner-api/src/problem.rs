//! The swing problem every backend solves.

use crate::traj::{CubicPolyTraj, swing_y};
use crate::{Checked, ExoParams, HeightProfile, PlanError, Result};

/// The swing's timing, shared by every backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTiming {
    /// Swing duration (s).
    pub duration_s: f64,
    /// Fraction of the swing during which y is held while the foot lifts.
    pub lift_off_delay: f64,
}

/// One swing of one foot: from `start_y_m` to `goal_y_m` (foot centroid, robot frame),
/// over the raw obstacle profile of the swing track.
///
/// Built by [`SwingProblem::new`], which validates it and computes the enlarged profile
/// f2 once, so that every backend and the referee judge against the same f2.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingProblem {
    start_y_m: f64,
    goal_y_m: f64,
    profile: HeightProfile,
    enlarged: HeightProfile,
    foot_length_m: f64,
    max_step_height_m: f64,
    enlarge_dy_m: f64,
    enlarge_dz_m: f64,
    timing: SwingTiming,
}

impl SwingProblem {
    /// A swing from `start_y_m` to `goal_y_m` over `profile` (the obstacle points on the
    /// swing foot's track), with the limits and timing of `params`.
    pub fn new(
        params: &Checked<ExoParams>,
        start_y_m: f64,
        goal_y_m: f64,
        profile: HeightProfile,
    ) -> Result<Self> {
        for (field, v) in [("start_y_m", start_y_m), ("goal_y_m", goal_y_m)] {
            if !v.is_finite() {
                return Err(PlanError::problem(field, v, "not finite"));
            }
        }
        let reach = params.max_step_length_m + params.foot_length_m;
        if (goal_y_m - start_y_m).abs() > 2.0 * reach {
            return Err(PlanError::problem(
                "goal_y_m",
                goal_y_m,
                format!("{:.3} m from the start, beyond any step", goal_y_m - start_y_m),
            ));
        }
        let enlarged = profile.enlarge(params.enlarge_dy_m(), params.enlarge_dz_m())?;
        Ok(Self {
            start_y_m,
            goal_y_m,
            profile,
            enlarged,
            foot_length_m: params.foot_length_m,
            max_step_height_m: params.max_step_height_m,
            enlarge_dy_m: params.enlarge_dy_m(),
            enlarge_dz_m: params.enlarge_dz_m(),
            timing: SwingTiming {
                duration_s: params.step_duration_s,
                lift_off_delay: params.lift_off_delay,
            },
        })
    }

    /// The swing of DESIGN.md's gait: with the support heel at `support_heel_y_m` and the
    /// hip midway between the heels, the swing heel starts at `−support_heel_y_m`, so the
    /// swing centroid starts at `−support_heel_y_m + foot_length/2`.
    pub fn from_gait(
        params: &Checked<ExoParams>,
        support_heel_y_m: f64,
        goal_y_m: f64,
        profile: HeightProfile,
    ) -> Result<Self> {
        if !support_heel_y_m.is_finite() {
            return Err(PlanError::problem(
                "support_heel_y_m",
                support_heel_y_m,
                "not finite",
            ));
        }
        let start = -support_heel_y_m + params.foot_length_m / 2.0;
        Self::new(params, start, goal_y_m, profile)
    }

    /// Start of the swing foot centroid (m).
    pub fn start_y_m(&self) -> f64 {
        self.start_y_m
    }

    /// Goal of the swing foot centroid (m).
    pub fn goal_y_m(&self) -> f64 {
        self.goal_y_m
    }

    /// The raw obstacle profile f.
    pub fn profile(&self) -> &HeightProfile {
        &self.profile
    }

    /// The enlarged profile f2 the centroid must stay above.
    pub fn enlarged(&self) -> &HeightProfile {
        &self.enlarged
    }

    /// Foot length (m).
    pub fn foot_length_m(&self) -> f64 {
        self.foot_length_m
    }

    /// Highest allowed centroid height (m).
    pub fn max_step_height_m(&self) -> f64 {
        self.max_step_height_m
    }

    /// The horizontal enlargement (m): foot/2 plus the margin.
    pub fn enlarge_dy_m(&self) -> f64 {
        self.enlarge_dy_m
    }

    /// The vertical enlargement (m).
    pub fn enlarge_dz_m(&self) -> f64 {
        self.enlarge_dz_m
    }

    /// The shared swing timing.
    pub fn timing(&self) -> SwingTiming {
        self.timing
    }

    /// A copy with another lift-off delay (for backends that search over it).
    pub fn with_lift_off_delay(&self, lift_off_delay: f64) -> Result<Self> {
        crate::params::check_lift_off_delay(lift_off_delay)?;
        let mut p = self.clone();
        p.timing.lift_off_delay = lift_off_delay;
        Ok(p)
    }

    /// The shared forward motion y(t) of this swing.
    pub fn y_trajectory(&self) -> Result<CubicPolyTraj> {
        swing_y(
            self.start_y_m,
            self.goal_y_m,
            self.timing.duration_s,
            self.timing.lift_off_delay,
        )
    }

    /// The highest point of f2 the swing passes over, `None` for a free step.
    pub fn max_enlarged_height_on_path_m(&self) -> Option<f64> {
        self.enlarged.max_height_between(self.start_y_m, self.goal_y_m)
    }

    /// True when no enlarged obstacle lies between start and goal.
    pub fn is_free(&self) -> bool {
        self.max_enlarged_height_on_path_m().is_none()
    }

    /// Algorithm 10's initial height: the max obstacle height on the path plus the
    /// vertical enlargement (just the enlargement for a free step: 9.5 cm for a 25 cm foot).
    pub fn initial_height_m(&self) -> f64 {
        self.max_enlarged_height_on_path_m().unwrap_or(self.enlarge_dz_m)
    }

    /// Conditions under which no trajectory can exist, shared by every backend:
    /// the centroid rests on the floor at start and goal, so neither may lie over f2, and
    /// it must rise above f2 wherever it passes, so f2 may nowhere exceed the max height.
    pub fn check_feasible(&self) -> Result<()> {
        for (what, y) in [("start", self.start_y_m), ("goal", self.goal_y_m)] {
            if let Some(h) = self.enlarged.height_at(y) {
                let (lo, hi) = self.enlarged.support().unwrap_or((y, y));
                return Err(PlanError::Infeasible {
                    reason: format!(
                        "the swing {what} y = {y:.3} m lies over the enlarged obstacle \
                         ({lo:.3}..{hi:.3} m, {h:.3} m high) where the foot rests on the floor"
                    ),
                });
            }
        }
        if let Some(h) = self.max_enlarged_height_on_path_m()
            && h > self.max_step_height_m
        {
            return Err(PlanError::Infeasible {
                reason: format!(
                    "the enlarged obstacle on the path is {h:.3} m high, above the max step height {:.3} m",
                    self.max_step_height_m
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxes(b: &[(f64, f64, f64)]) -> HeightProfile {
        HeightProfile::from_boxes(b, 0.01).unwrap()
    }

    #[test]
    fn free_step_starts_at_the_enlargement_height() {
        // Thesis experiment (c): the obstacle lies beyond the step.
        let p = Checked::<ExoParams>::default();
        let prob = SwingProblem::from_gait(&p, 0.05, 0.275, boxes(&[(0.55, 0.72, 0.17)])).unwrap();
        assert!((prob.start_y_m() - 0.075).abs() < 1e-12);
        assert!(prob.is_free());
        assert!((prob.initial_height_m() - 0.0955).abs() < 1e-4);
        prob.check_feasible().unwrap();
    }

    #[test]
    fn obstacle_on_the_path_sets_the_initial_height() {
        let p = Checked::<ExoParams>::default();
        let prob = SwingProblem::from_gait(&p, 0.235, 0.625, boxes(&[(0.15, 0.32, 0.17)])).unwrap();
        assert!((prob.initial_height_m() - (0.17 + p.enlarge_dz_m())).abs() < 1e-12);
    }

    #[test]
    fn infeasible_cases_are_named() {
        let p = Checked::<ExoParams>::default();
        let tall = SwingProblem::new(&p, 0.0, 0.6, boxes(&[(0.25, 0.3, 0.35)])).unwrap();
        let e = tall.check_feasible().unwrap_err();
        assert!(matches!(e, PlanError::Infeasible { .. }) && e.to_string().contains("max step height"));
        let goal_in = SwingProblem::new(&p, 0.0, 0.6, boxes(&[(0.55, 0.65, 0.05)])).unwrap();
        assert!(goal_in.check_feasible().unwrap_err().to_string().contains("goal"));
        let long = SwingProblem::new(&p, 0.0, 0.6, boxes(&[(0.05, 0.55, 0.05)])).unwrap();
        assert!(long.check_feasible().unwrap_err().to_string().contains("start"));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let p = Checked::<ExoParams>::default();
        let empty = HeightProfile::empty(0.01).unwrap();
        assert!(SwingProblem::new(&p, f64::NAN, 0.5, empty.clone()).is_err());
        assert!(SwingProblem::new(&p, 0.0, 10.0, empty.clone()).is_err());
        // Parameters out of range cannot even be given: checked as they are made.
        let bad = p.with(|p| p.foot_length_m = -1.0).unwrap_err();
        assert_eq!((bad.section, bad.key), ("exo", "foot_length_m"));
    }
}
