//! The gates every published step passes (DESIGN.md § Safe steps), and the re-planning
//! that makes a step fit before it is given up.
//!
//! [`plan_safe_step`] plans the swing, solves both legs and checks, in this order:
//!
//! 1. **legs** — thigh, shank and sole of the swing leg against the swing track's raw
//!    profile, and of the support leg against the support track's, at least
//!    `leg_margin_m` away; with the `level` ankle the swing sole never below the floor
//!    (with `fixed` the thesis's toe dips below it: reported, not gated);
//! 2. **joint positions** inside [`JointLimits`];
//! 3. **joint rates** within the limit.
//!
//! A rate that is too fast stretches the swing: the step is re-planned with
//! `step_duration_s` scaled by the overshoot (the whole swing, lift-off delay included,
//! scales in time, so clearance is certified again for the new timing by the referee) up
//! to `max_step_duration_s`. Legs too close or a joint out of range re-plan with the
//! enlargement margin raised in [`REPLAN_MARGIN_STEP_M`] steps up to
//! `max_replan_margin_m`. Only when nothing admissible is found is the outcome an error,
//! naming the joint or body part and the figure. A [`SafeStep`] can be made by nothing
//! else, so holding one proves the gates were passed.

use serde::Serialize;

use crate::Checked;
use crate::kinematics::{AnkleModel, Side, StepKinematics, solve_step};
use crate::referee::{LegClearance, TOLERANCE_M, floor_clearance, leg_clearance};
use crate::{
    ExoParams, HeightProfile, JointLimits, LimitViolation, PlanError, Result, SwingPlan, SwingPlanner,
    SwingProblem,
};

/// Sample period of joint trajectories (s): 101 samples over a 1 s swing.
pub const JOINT_SAMPLE_PERIOD_S: f64 = 0.01;

/// Step by which the enlargement margin is raised when the legs come too close (m).
pub const REPLAN_MARGIN_STEP_M: f64 = 0.01;

/// Re-plans for the rate gate at one margin, at most (each stretches the swing).
const MAX_TIME_SCALINGS: usize = 8;

/// Headroom kept below the rate limit when a swing is stretched (fraction).
const RATE_HEADROOM: f64 = 0.01;

/// Samples of a joint trajectory over `duration_s`.
pub fn joint_samples(duration_s: f64) -> usize {
    (duration_s / JOINT_SAMPLE_PERIOD_S).ceil() as usize + 1
}

/// The step to plan: who swings, from where to where, over what.
#[derive(Debug, Clone, Copy)]
pub struct StepRequest<'a> {
    /// The swing leg.
    pub swing: Side,
    /// The support heel's y (m); the swing heel starts at its mirror (DESIGN.md).
    pub support_heel_y_m: f64,
    /// The swing centroid's goal (m).
    pub goal_y_m: f64,
    /// Raw obstacle profile of the swing track.
    pub swing_profile: &'a HeightProfile,
    /// Raw obstacle profile of the support track.
    pub support_profile: &'a HeightProfile,
}

/// What the gates measured on the step that passed them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SafetyReport {
    /// The swing leg against the swing track.
    pub swing_leg: LegClearance,
    /// The support leg against the support track.
    pub support_leg: LegClearance,
    /// Lowest point of the swing sole above the floor between lift-off and touch-down
    /// (m); negative with the `fixed` ankle, whose toe dips below the floor.
    pub floor_clearance_m: f64,
    /// When that lowest point occurs (s).
    pub floor_t_s: f64,
    /// The swing's duration after time scaling (s).
    pub duration_s: f64,
    /// The fastest joint rate (rad/s).
    pub max_joint_rate_rad_s: f64,
    /// Enlargement margin added to `enlarge_margin_m` to clear the legs (m).
    pub extra_margin_m: f64,
    /// Plans made to find this step (1 when the first fitted).
    pub attempts: u32,
}

impl SafetyReport {
    /// The smaller of the two legs' obstacle distances (m), `None` without obstacles.
    pub fn leg_clearance_m(&self) -> Option<f64> {
        match (self.swing_leg.min_distance_m, self.support_leg.min_distance_m) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

/// A step that passed every gate. Only [`plan_safe_step`] makes one.
#[derive(Debug, Clone)]
pub struct SafeStep {
    problem: SwingProblem,
    plan: SwingPlan,
    kinematics: StepKinematics,
    report: SafetyReport,
}

impl SafeStep {
    /// The swing problem solved (with the timing and margin actually used).
    pub fn problem(&self) -> &SwingProblem {
        &self.problem
    }

    /// The backend's plan.
    pub fn plan(&self) -> &SwingPlan {
        &self.plan
    }

    /// Both legs and the joint trajectory.
    pub fn kinematics(&self) -> &StepKinematics {
        &self.kinematics
    }

    /// What the gates measured.
    pub fn report(&self) -> &SafetyReport {
        &self.report
    }
}

/// Which gate refused a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gate {
    /// A leg too close to an obstacle.
    Legs,
    /// The swing sole below the floor.
    Floor,
    /// A joint outside its range.
    JointPosition,
    /// A joint faster than the rate limit.
    JointRate,
}

impl Gate {
    /// The gate's name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Gate::Legs => "legs",
            Gate::Floor => "floor",
            Gate::JointPosition => "joint-position",
            Gate::JointRate => "joint-rate",
        }
    }
}

fn refused(gate: Gate, reason: String) -> PlanError {
    PlanError::Unsafe { gate, reason }
}

fn leg_failure(leg: &str, c: &LegClearance, margin_m: f64) -> Option<PlanError> {
    let d = c.min_distance_m?;
    (d < margin_m - TOLERANCE_M).then(|| {
        let part = c.worst_part.map_or("leg", |p| p.as_str());
        let at = c.worst_t_s.unwrap_or(f64::NAN);
        let how = if d < 0.0 {
            format!("{:.1} mm into the obstacle", -d * 1e3)
        } else {
            format!("{:.1} mm from the obstacle", d * 1e3)
        };
        refused(
            Gate::Legs,
            format!("the {leg} {part} comes {how} at t = {at:.3} s (leg_margin_m = {margin_m} m)"),
        )
    })
}

/// What the gates said of one candidate step.
enum Verdict {
    /// It passed.
    Safe(Box<SafeStep>),
    /// A leg, the floor or a joint's range refused it: a larger margin may help.
    Refused(PlanError),
    /// A joint is too fast: a longer swing helps.
    TooFast {
        /// The violation, in words.
        why: String,
        /// The fastest rate (rad/s).
        rate_rad_s: f64,
    },
}

/// Plans one candidate: `params` with the swing duration and margin of this attempt.
fn plan_candidate(
    p: &Checked<ExoParams>,
    planner: &dyn SwingPlanner,
    request: &StepRequest<'_>,
) -> Result<(SwingProblem, SwingPlan, StepKinematics)> {
    let problem = SwingProblem::from_gait(
        p,
        request.support_heel_y_m,
        request.goal_y_m,
        request.swing_profile.clone(),
    )?;
    let plan = planner.plan(&problem)?;
    let samples = joint_samples(p.step_duration_s);
    let kinematics = solve_step(
        p,
        request.swing,
        request.support_heel_y_m,
        plan.trajectory().curve(),
        samples,
    )?;
    Ok((problem, plan, kinematics))
}

/// Judges a candidate by every gate, in the module's order.
fn judge_candidate(
    p: &ExoParams,
    limits: &JointLimits,
    request: &StepRequest<'_>,
    (problem, plan, kinematics): (SwingProblem, SwingPlan, StepKinematics),
) -> Verdict {
    let swing_poses = || kinematics.poses.iter().map(|s| (s.t_s, &s.swing));
    let swing_leg = leg_clearance(swing_poses(), request.swing_profile);
    let support_leg = leg_clearance(
        kinematics.poses.iter().map(|s| (s.t_s, &s.support)),
        request.support_profile,
    );
    let (floor_m, floor_t_s) = floor_clearance(swing_poses()).unwrap_or((0.0, 0.0));
    let legs = leg_failure("swing", &swing_leg, p.leg_margin_m)
        .or_else(|| leg_failure("support", &support_leg, p.leg_margin_m))
        .or_else(|| {
            (p.ankle == AnkleModel::Level && floor_m < -TOLERANCE_M).then(|| {
                refused(
                    Gate::Floor,
                    format!(
                        "the swing sole goes {:.1} mm below the floor at t = {floor_t_s:.3} s",
                        -floor_m * 1e3
                    ),
                )
            })
        });
    if let Some(e) = legs {
        return Verdict::Refused(e);
    }
    match limits.check_trajectory(&kinematics.joints) {
        Ok(()) => {
            let report = SafetyReport {
                swing_leg,
                support_leg,
                floor_clearance_m: floor_m,
                floor_t_s,
                duration_s: p.step_duration_s,
                max_joint_rate_rad_s: kinematics.joints.max_rate_rad_s(),
                // The caller knows these.
                extra_margin_m: 0.0,
                attempts: 0,
            };
            Verdict::Safe(Box::new(SafeStep {
                problem,
                plan,
                kinematics,
                report,
            }))
        }
        Err(v @ LimitViolation::Rate { rate_rad_s, .. }) => Verdict::TooFast {
            why: v.to_string(),
            rate_rad_s,
        },
        Err(v) => Verdict::Refused(refused(Gate::JointPosition, v.to_string())),
    }
}

/// Plans `request` with `planner` and returns it only if it passes every gate, after time
/// scaling and margin re-planning as the module describes; otherwise the planner's error
/// (when even the first plan fails) or the gate's, naming what failed.
pub fn plan_safe_step(
    params: &Checked<ExoParams>,
    limits: &Checked<JointLimits>,
    planner: &dyn SwingPlanner,
    request: &StepRequest<'_>,
) -> Result<SafeStep> {
    let margins = (params.max_replan_margin_m / REPLAN_MARGIN_STEP_M + 1e-9).floor() as usize;
    let max_s = params.max_step_duration_s;
    let mut attempts = 0;
    // Why the last candidate at a smaller margin was refused.
    let mut refusal: Option<PlanError> = None;
    for k in 0..=margins {
        let extra = k as f64 * REPLAN_MARGIN_STEP_M;
        // Each attempt's parameters checked as they are made: a margin and a swing
        // stretched within their bounds.
        let mut p = params.with(|p| p.enlarge_margin_m += extra)?;
        for scaling in 0..=MAX_TIME_SCALINGS {
            attempts += 1;
            let candidate = match plan_candidate(&p, planner, request) {
                Ok(c) => c,
                // A re-plan that finds nothing keeps the reason the first plan was refused.
                Err(e) => return Err(refusal.unwrap_or(e)),
            };
            match judge_candidate(&p, limits, request, candidate) {
                Verdict::Safe(mut step) => {
                    step.report.extra_margin_m = extra;
                    step.report.attempts = attempts;
                    return Ok(*step);
                }
                Verdict::Refused(e) => {
                    refusal = Some(e);
                    break;
                }
                // Stretched as far as allowed and still too fast: a larger margin only
                // lifts the foot higher, which is faster still.
                Verdict::TooFast { why, .. } if p.step_duration_s >= max_s => {
                    return Err(refused(
                        Gate::JointRate,
                        format!("{why}, even with the swing stretched to max_step_duration_s = {max_s} s"),
                    ));
                }
                Verdict::TooFast { why, .. } if scaling == MAX_TIME_SCALINGS => {
                    return Err(refused(
                        Gate::JointRate,
                        format!(
                            "{why} after {MAX_TIME_SCALINGS} time scalings to {} s",
                            p.step_duration_s
                        ),
                    ));
                }
                Verdict::TooFast { rate_rad_s, .. } => {
                    // Rates scale as 1/duration when the whole swing scales in time.
                    let d = p.step_duration_s;
                    let needed = d * rate_rad_s.abs() / limits.max_rate_rad_s * (1.0 + RATE_HEADROOM);
                    let needed = (needed * 1e3).ceil() * 1e-3;
                    p = p.with(|p| p.step_duration_s = needed.min(max_s))?;
                }
            }
        }
    }
    // Every margin was tried and refused (a refusal is recorded before each break).
    Err(refusal.unwrap_or_else(|| refused(Gate::Legs, format!("no step fits after {attempts} plans"))))
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::sync::Arc;

    use super::*;
    use crate::traj::PolySwing;
    use crate::{PlanStats, PlanStatus};

    /// The thesis's curve `above_m` over algorithm 10's initial height (so a larger
    /// enlargement margin lifts it), at the first mult of a grid that the referee accepts.
    #[derive(Debug, Default)]
    struct Lift {
        above_m: f64,
        /// Plans asked of it.
        calls: std::sync::atomic::AtomicUsize,
    }

    impl Lift {
        fn new(above_m: f64) -> Self {
            Self {
                above_m,
                ..Self::default()
            }
        }
    }

    impl SwingPlanner for Lift {
        fn name(&self) -> &str {
            "lift"
        }

        fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan> {
            self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let height = problem.initial_height_m() + self.above_m;
            let mut last = None;
            for i in 0..40 {
                let mult = 1.3 + 0.05 * f64::from(i);
                let curve = PolySwing::thesis(problem.y_trajectory()?, mult, height)?;
                match SwingPlan::judged(
                    "lift",
                    PlanStatus::Feasible,
                    Arc::new(curve),
                    problem,
                    BTreeMap::new(),
                    PlanStats::default(),
                ) {
                    Ok(plan) => return Ok(plan),
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap())
        }
    }

    fn profile(boxes: &[(f64, f64, f64)]) -> HeightProfile {
        HeightProfile::from_boxes(boxes, 0.01).unwrap()
    }

    /// Thesis experiment (a): a 17 cm box 15–32 cm ahead.
    fn thesis_a(
        params: &crate::Checked<ExoParams>,
        limits: &crate::Checked<JointLimits>,
        support: &HeightProfile,
    ) -> Result<SafeStep> {
        over(&[(0.15, 0.32, 0.17)], params, limits, support)
    }

    /// The step of thesis experiment (a) over other boxes.
    fn over(
        boxes: &[(f64, f64, f64)],
        params: &crate::Checked<ExoParams>,
        limits: &crate::Checked<JointLimits>,
        support: &HeightProfile,
    ) -> Result<SafeStep> {
        let swing = profile(boxes);
        plan_safe_step(params, limits, &Lift::new(0.09), &thesis_a_step(&swing, support))
    }

    /// Experiment (a)'s step, over `swing` and beside `support`.
    fn thesis_a_step<'a>(swing: &'a HeightProfile, support: &'a HeightProfile) -> StepRequest<'a> {
        StepRequest {
            swing: Side::Right,
            support_heel_y_m: 0.235,
            goal_y_m: 0.625,
            swing_profile: swing,
            support_profile: support,
        }
    }

    /// Whether `e` is a refusal by `gate`.
    fn refused_by(e: &PlanError, gate: Gate) -> bool {
        matches!(e, PlanError::Unsafe { gate: g, .. } if *g == gate)
    }

    fn none() -> HeightProfile {
        HeightProfile::empty(0.01).unwrap()
    }

    #[test]
    fn a_step_that_fits_is_planned_once_and_reported() {
        let step = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &none(),
        )
        .unwrap();
        let r = step.report();
        assert_eq!((r.attempts, r.duration_s, r.extra_margin_m), (1, 1.0, 0.0));
        assert!(r.swing_leg.min_distance_m.unwrap() > 0.0);
        assert_eq!(r.support_leg.min_distance_m, None, "nothing on the support track");
        assert!(
            r.floor_clearance_m >= -1e-12 && r.floor_clearance_m < 1e-9,
            "{r:?}"
        );
        assert_eq!(step.kinematics().joints.t_s.len(), 101);
        assert_eq!(r.max_joint_rate_rad_s, step.kinematics().joints.max_rate_rad_s());
    }

    #[test]
    fn too_fast_a_step_is_stretched_in_time_until_it_fits() {
        let first = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &none(),
        )
        .unwrap();
        let rate = first.report().max_joint_rate_rad_s;
        let limits = Checked::new(JointLimits {
            max_rate_rad_s: 0.6 * rate,
            ..JointLimits::default()
        })
        .unwrap();
        let step = thesis_a(&crate::Checked::<ExoParams>::default(), &limits, &none()).unwrap();
        let r = step.report();
        assert!(r.max_joint_rate_rad_s <= limits.max_rate_rad_s, "{r:?}");
        assert!(r.duration_s > 1.0 / 0.6 - 1e-3 && r.duration_s < 1.8, "{r:?}");
        assert!(r.attempts >= 2);
        // The problem carries the new timing and the trajectory its samples, 10 ms apart.
        assert_eq!(step.problem().timing().duration_s, r.duration_s);
        let t = &step.kinematics().joints.t_s;
        assert_eq!(*t.last().unwrap(), r.duration_s);
        assert!(t[1] - t[0] <= JOINT_SAMPLE_PERIOD_S + 1e-12);
        assert!(step.plan().clearance().min_clearance_m.unwrap() >= 0.0);
        limits.check_trajectory(&step.kinematics().joints).unwrap();
    }

    #[test]
    fn a_rate_no_stretch_can_meet_is_refused_naming_the_joint() {
        let params = Checked::new(ExoParams {
            max_step_duration_s: 1.2,
            ..ExoParams::default()
        })
        .unwrap();
        let limits = Checked::new(JointLimits {
            max_rate_rad_s: 0.5,
            ..JointLimits::default()
        })
        .unwrap();
        let e = thesis_a(&params, &limits, &none()).unwrap_err();
        let text = e.to_string();
        assert!(refused_by(&e, Gate::JointRate), "{e}");
        assert!(
            text.contains("max_step_duration_s = 1.2") && text.contains("rad/s"),
            "{text}"
        );
        assert!(
            ["hip", "knee", "ankle"].iter().any(|j| text.contains(j)),
            "{text}"
        );
    }

    #[test]
    fn a_joint_range_no_step_can_meet_is_refused_naming_the_joint() {
        let limits = Checked::new(JointLimits {
            knee_max_deg: 10.0,
            ..JointLimits::default()
        })
        .unwrap();
        let e = thesis_a(&crate::Checked::<ExoParams>::default(), &limits, &none()).unwrap_err();
        assert!(
            matches!(
                e,
                PlanError::Unsafe {
                    gate: Gate::JointPosition,
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("knee") && e.to_string().contains("10.0°"),
            "{e}"
        );
        // Limits that cannot be used are refused as they are made, naming the key.
        let bad = Checked::new(JointLimits {
            hip_min_deg: f64::NAN,
            ..JointLimits::default()
        })
        .unwrap_err();
        assert!(bad.to_string().contains("[joints] `hip_min_deg` = NaN"), "{bad}");
    }

    #[test]
    fn legs_too_close_re_plan_with_a_larger_margin() {
        // A low box leaves room for higher steps, which a larger margin asks for.
        let low = [(0.20, 0.26, 0.06)];
        let limits = Checked::<JointLimits>::default();
        let first = over(&low, &crate::Checked::<ExoParams>::default(), &limits, &none()).unwrap();
        let d = first.report().swing_leg.min_distance_m.unwrap();
        let params = Checked::new(ExoParams {
            leg_margin_m: d + 0.005,
            ..ExoParams::default()
        })
        .unwrap();
        let step = over(&low, &params, &limits, &none()).unwrap();
        let r = step.report();
        assert!(r.extra_margin_m > 0.0 && r.attempts >= 2, "{r:?}");
        assert!(
            r.swing_leg.min_distance_m.unwrap() >= params.leg_margin_m - 1e-9,
            "{r:?}"
        );
        // A margin no step can keep: refused, naming the part and the margin.
        let far = Checked::new(ExoParams {
            leg_margin_m: 0.3,
            ..ExoParams::default()
        })
        .unwrap();
        let e = thesis_a(&far, &crate::Checked::<JointLimits>::default(), &none()).unwrap_err();
        assert!(matches!(e, PlanError::Unsafe { gate: Gate::Legs, .. }), "{e}");
        assert!(
            e.to_string().contains("swing") && e.to_string().contains("leg_margin_m = 0.3"),
            "{e}"
        );
    }

    /// A planner that keeps its first plan whatever it is asked after: a swing stretched
    /// in time comes out as fast as before.
    #[derive(Debug, Default)]
    struct Stubborn {
        lift: Lift,
        first: std::sync::Mutex<Option<SwingPlan>>,
    }

    impl SwingPlanner for Stubborn {
        fn name(&self) -> &str {
            "stubborn"
        }

        fn plan(&self, problem: &SwingProblem) -> Result<SwingPlan> {
            let mut first = self.first.lock().unwrap();
            if first.is_none() {
                *first = Some(self.lift.plan(problem)?);
            }
            Ok(first.clone().unwrap())
        }
    }

    #[test]
    fn time_scaling_gives_up_after_its_last_stretch() {
        let swing = profile(&[(0.15, 0.32, 0.17)]);
        let support = none();
        let request = thesis_a_step(&swing, &support);
        let params = Checked::<ExoParams>::default();
        let planner = Stubborn {
            lift: Lift::new(0.09),
            ..Stubborn::default()
        };
        let rate = plan_safe_step(&params, &Checked::<JointLimits>::default(), &planner, &request)
            .unwrap()
            .report()
            .max_joint_rate_rad_s;
        // Just too fast for the limit: each stretch asks ~1.5 % more time and gets the same
        // rates, far from max_step_duration_s after the last one.
        let limits = Checked::new(JointLimits {
            max_rate_rad_s: rate / 1.005,
            ..JointLimits::default()
        })
        .unwrap();
        let e = plan_safe_step(&params, &limits, &planner, &request).unwrap_err();
        assert!(refused_by(&e, Gate::JointRate), "{e}");
        assert!(
            e.to_string()
                .contains(&format!("after {MAX_TIME_SCALINGS} time scalings")),
            "{e}"
        );
    }

    #[test]
    fn every_margin_up_to_the_largest_is_tried_once() {
        // A low box and a leg margin no step keeps: every margin plans, and is refused.
        let low = profile(&[(0.20, 0.26, 0.06)]);
        let support = none();
        let request = thesis_a_step(&low, &support);
        // 0.03 / 0.01 rounds below 3 in floating point: still four margins, 0 to 3 cm.
        for (max_m, plans) in [(0.05, 6), (0.03, 4), (0.0, 1)] {
            let params = Checked::new(ExoParams {
                leg_margin_m: 0.3,
                max_replan_margin_m: max_m,
                ..ExoParams::default()
            })
            .unwrap();
            let planner = Lift::new(0.09);
            let e =
                plan_safe_step(&params, &Checked::<JointLimits>::default(), &planner, &request).unwrap_err();
            assert!(matches!(e, PlanError::Unsafe { gate: Gate::Legs, .. }), "{e}");
            assert_eq!(
                planner.calls.load(std::sync::atomic::Ordering::Relaxed),
                plans,
                "max_replan_margin_m = {max_m}"
            );
        }
    }

    #[test]
    fn the_leg_margin_is_kept_to_its_tolerance() {
        let at = |d: f64| LegClearance {
            min_distance_m: Some(d),
            worst_t_s: Some(0.5),
            worst_part: Some(crate::referee::LegPart::Shank),
        };
        let m = 0.02;
        assert!(leg_failure("swing", &at(m), m).is_none());
        assert!(leg_failure("swing", &at(m - TOLERANCE_M), m).is_none());
        assert!(leg_failure("swing", &at(m - 2.0 * TOLERANCE_M), m).is_some());
        let touching = leg_failure("swing", &at(0.0), m).unwrap().to_string();
        assert!(
            touching.contains("the swing shank comes 0.0 mm from the obstacle at t = 0.500 s"),
            "{touching}"
        );
        let into = leg_failure("support", &at(-0.003), m).unwrap().to_string();
        assert!(
            into.contains("support shank comes 3.0 mm into the obstacle"),
            "{into}"
        );
    }

    #[test]
    fn the_support_leg_is_judged_against_its_own_track() {
        // A box under the support foot (heel at 0.235 m, toe at 0.485 m).
        let support = profile(&[(0.30, 0.40, 0.05)]);
        let e = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &support,
        )
        .unwrap_err();
        assert!(e.to_string().contains("support sole"), "{e}");
        assert!(e.to_string().contains("mm into the obstacle"), "{e}");
        // The same box well ahead of the support toe is fine.
        let ahead = profile(&[(0.70, 0.80, 0.05)]);
        let step = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &ahead,
        )
        .unwrap();
        let r = step.report();
        assert!(r.support_leg.min_distance_m.unwrap() > 0.2);
        // The step's leg clearance is the nearer of the two legs'.
        let both = [
            r.swing_leg.min_distance_m.unwrap(),
            r.support_leg.min_distance_m.unwrap(),
        ];
        assert_eq!(r.leg_clearance_m(), Some(both[0].min(both[1])));
        let only_swing = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &none(),
        )
        .unwrap();
        assert_eq!(
            only_swing.report().leg_clearance_m(),
            only_swing.report().swing_leg.min_distance_m
        );
    }

    #[test]
    fn the_fixed_ankle_reports_its_floor_penetration_without_gating_it() {
        let fixed = Checked::new(ExoParams {
            ankle: AnkleModel::Fixed,
            ..ExoParams::default()
        })
        .unwrap();
        let step = thesis_a(&fixed, &crate::Checked::<JointLimits>::default(), &none()).unwrap();
        assert!(step.report().floor_clearance_m < -0.05, "{:?}", step.report());
        assert_eq!(step.kinematics().joints.names.len(), 4);
        let level = thesis_a(
            &crate::Checked::<ExoParams>::default(),
            &crate::Checked::<JointLimits>::default(),
            &none(),
        )
        .unwrap();
        assert_eq!(level.kinematics().joints.names.len(), 6);
    }

    /// A swing sole below the floor is refused with the level ankle, whatever let it
    /// through (here a plan built around the referee), and only reported with `fixed`.
    #[test]
    fn the_floor_gate_refuses_a_level_sole_below_the_floor() {
        let problem =
            SwingProblem::from_gait(&crate::Checked::<ExoParams>::default(), 0.2, 0.5, none()).unwrap();
        // The thesis's curve with a negative peak: 3 cm into the floor.
        let curve = PolySwing::thesis(problem.y_trajectory().unwrap(), 2.0, -0.03).unwrap();
        let plan = SwingPlan::unjudged(&curve, &problem);
        let empty = none();
        let request = StepRequest {
            swing: Side::Left,
            support_heel_y_m: 0.2,
            goal_y_m: 0.5,
            swing_profile: &empty,
            support_profile: &empty,
        };
        for (ankle, refused_by_floor) in [(AnkleModel::Level, true), (AnkleModel::Fixed, false)] {
            let p = Checked::new(ExoParams {
                ankle,
                ..ExoParams::default()
            })
            .unwrap();
            let kinematics = solve_step(&p, Side::Left, 0.2, plan.trajectory().curve(), 101).unwrap();
            let verdict = judge_candidate(
                &p,
                &crate::Checked::<JointLimits>::default(),
                &request,
                (problem.clone(), plan.clone(), kinematics),
            );
            match verdict {
                Verdict::Refused(PlanError::Unsafe {
                    gate: Gate::Floor,
                    reason,
                }) => {
                    assert!(refused_by_floor, "{ankle:?}: {reason}");
                    assert!(reason.contains("30.0 mm below the floor"), "{reason}");
                }
                Verdict::Refused(e) => panic!("{ankle:?}: {e}"),
                Verdict::Safe(s) => {
                    assert!(!refused_by_floor, "{ankle:?} passed the floor gate");
                    assert!(s.report().floor_clearance_m < -0.03);
                }
                Verdict::TooFast { why, .. } => panic!("{ankle:?}: {why}"),
            }
        }
    }

    #[test]
    fn gates_have_their_report_names() {
        for (gate, name) in [
            (Gate::Legs, "legs"),
            (Gate::Floor, "floor"),
            (Gate::JointPosition, "joint-position"),
            (Gate::JointRate, "joint-rate"),
        ] {
            assert_eq!(gate.as_str(), name);
        }
    }
}
