//! The conformance suite every backend runs, written once.
//!
//! A backend crate invokes it with one line in a test file:
//!
//! ```ignore
//! planner_api::conformance_suite!(my_backend::Planner::new(Default::default()).unwrap());
//! ```
//!
//! The problems: the six thesis experiments (tables 3.1–3.6 as boxes, the real
//! measures; start = −support heel + foot/2; goal = the table's swing placement; the
//! support heel of (d) is 0.20 m as DESIGN.md explains), seeded random problems (1–2
//! boxes 2–20 cm tall within steps of 0.2–0.75 m) and problems that are infeasible by
//! construction. The assertions: every returned plan passes [`check_plan`]; infeasible
//! problems give [`PlanError::Infeasible`]; the same input gives the same output.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Checked, DEFAULT_BIN_M, ExoParams, HeightProfile, PlanError, SwingPlan, SwingProblem, referee};

/// Tolerance on start, goal and end velocities (m, m/s).
pub const ENDPOINT_TOL: f64 = 1e-9;

/// One of the thesis's experiments (a)–(f) and what the thesis reported for it.
#[derive(Debug, Clone, PartialEq)]
pub struct ThesisExperiment {
    /// "a" … "f".
    pub name: &'static str,
    /// Obstacles on the swing track: `(near_y_m, far_y_m, height_m)`.
    pub boxes: Vec<(f64, f64, f64)>,
    /// Support heel (m).
    pub support_heel_y_m: f64,
    /// Swing foot final placement, centroid (m).
    pub goal_y_m: f64,
    /// The thesis's CFFTG result: mult.
    pub thesis_mult: f64,
    /// The thesis's CFFTG result: step height (m).
    pub thesis_height_m: f64,
    /// The thesis's CFFTG iterations.
    pub thesis_iterations: u32,
}

/// The six experiments of thesis §3.2 (tables 3.1–3.6, real measures).
pub fn thesis_experiments() -> Vec<ThesisExperiment> {
    let e = |name, boxes: &[(f64, f64, f64)], heel, goal, mult, height, iterations| ThesisExperiment {
        name,
        boxes: boxes.iter().map(|&(d, l, h)| (d, d + l, h)).collect(),
        support_heel_y_m: heel,
        goal_y_m: goal,
        thesis_mult: mult,
        thesis_height_m: height,
        thesis_iterations: iterations,
    };
    vec![
        e("a", &[(0.15, 0.17, 0.17)], 0.235, 0.625, 2.19, 0.339, 9),
        e("b", &[(0.15, 0.17, 0.17)], 0.47, 0.635, 2.41, 0.358, 17),
        e("c", &[(0.55, 0.17, 0.17)], 0.05, 0.275, 2.0, 0.095, 1),
        // Table 3.4 gives a support heel of 0.16 m; see DESIGN.md for 0.20 m.
        e("d", &[(0.075, 0.17, 0.05)], 0.20, 0.515, 1.91, 0.237, 28),
        e(
            "e",
            &[(0.12, 0.10, 0.10), (0.79, 0.17, 0.17)],
            0.22,
            0.515,
            1.94,
            0.327,
            15,
        ),
        e("f", &[(0.325, 0.10, 0.10)], 0.0, 0.625, 1.76, 0.300, 14),
    ]
}

impl ThesisExperiment {
    /// The swing problem of this experiment.
    pub fn problem(&self, params: &Checked<ExoParams>) -> SwingProblem {
        let profile = HeightProfile::from_boxes(&self.boxes, DEFAULT_BIN_M).expect("thesis boxes are valid");
        SwingProblem::from_gait(params, self.support_heel_y_m, self.goal_y_m, profile)
            .expect("thesis problems are valid")
    }
}

/// A problem with a name for messages.
#[derive(Debug, Clone)]
pub struct NamedProblem {
    /// What it is.
    pub name: String,
    /// The problem.
    pub problem: SwingProblem,
}

/// The thesis experiments as named problems.
pub fn thesis_problems(params: &Checked<ExoParams>) -> Vec<NamedProblem> {
    thesis_experiments()
        .iter()
        .map(|e| NamedProblem {
            name: format!("thesis-{}", e.name),
            problem: e.problem(params),
        })
        .collect()
}

/// `n` seeded random problems: support heel 0–0.30 m, steps 0.2–0.75 m, 1–2 boxes
/// 2–20 cm tall and 3–20 cm long, placed so that the enlarged boxes leave start and goal
/// on the floor; where a step is too short for a box, the box lies beyond the goal.
pub fn random_problems(params: &Checked<ExoParams>, seed: u64, n: usize) -> Vec<NamedProblem> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let clear = params.enlarge_dy_m() + 2.0 * DEFAULT_BIN_M;
    (0..n)
        .map(|i| {
            let heel = rng.random_range(0.0..0.30);
            let start = -heel + params.foot_length_m / 2.0;
            let goal = start + rng.random_range(0.2..0.75);
            let boxes: Vec<(f64, f64, f64)> = (0..rng.random_range(1..=2))
                .map(|_| {
                    let height = rng.random_range(0.02..0.20);
                    let length = rng.random_range(0.03..0.20);
                    let (lo, hi) = (start + clear, goal - clear - length);
                    let near = if hi > lo {
                        rng.random_range(lo..hi)
                    } else {
                        goal + clear + rng.random_range(0.0..0.3)
                    };
                    (near, near + length, height)
                })
                .collect();
            let profile = HeightProfile::from_boxes(&boxes, DEFAULT_BIN_M).expect("random boxes are valid");
            NamedProblem {
                name: format!("random seed {seed} #{i}: start {start:.3} goal {goal:.3} boxes {boxes:.3?}"),
                problem: SwingProblem::new(params, start, goal, profile).expect("random problems are valid"),
            }
        })
        .collect()
}

/// Problems that have no solution by construction.
pub fn infeasible_problems(params: &Checked<ExoParams>) -> Vec<NamedProblem> {
    let make = |name: &str, start, goal, boxes: &[(f64, f64, f64)]| NamedProblem {
        name: name.to_owned(),
        problem: SwingProblem::new(
            params,
            start,
            goal,
            HeightProfile::from_boxes(boxes, DEFAULT_BIN_M).expect("valid boxes"),
        )
        .expect("valid problem"),
    };
    vec![
        make("too tall after enlargement", -0.1, 0.6, &[(0.2, 0.3, 0.35)]),
        make("too long to clear", 0.0, 0.6, &[(0.05, 0.55, 0.05)]),
        make("goal inside an obstacle", 0.0, 0.6, &[(0.55, 0.7, 0.05)]),
        make("start inside an obstacle", 0.1, 0.6, &[(0.0, 0.15, 0.1)]),
    ]
}

/// Instants at which [`brute_force_clearance`] looks at a plan.
pub const BRUTE_FORCE_SAMPLES: usize = 20_000;

/// The plan's clearance judged without the referee: at [`BRUTE_FORCE_SAMPLES`] instants
/// (and at the plan's own samples), the centroid's height above every raw obstacle bin
/// within the horizontal enlargement of it, less the vertical one — the continuous
/// dilation the referee's binned f2 bounds from above. `None` when the path passes over
/// no obstacle.
pub fn brute_force_clearance(problem: &SwingProblem, plan: &SwingPlan) -> Option<f64> {
    let curve = plan.trajectory().curve();
    let duration = curve.duration_s();
    let bins: Vec<(f64, f64, f64)> = problem.profile().bins().collect();
    let (dy, dz) = (problem.enlarge_dy_m(), problem.enlarge_dz_m());
    let instants = (0..BRUTE_FORCE_SAMPLES)
        .map(|i| duration * i as f64 / (BRUTE_FORCE_SAMPLES - 1) as f64)
        .chain(plan.trajectory().samples().iter().map(|s| s.t_s));
    let mut worst: Option<f64> = None;
    for t in instants {
        let s = curve.state(t);
        for &(lo, hi, h) in &bins {
            let gap = (lo - s.y_m).max(s.y_m - hi).max(0.0);
            if gap <= dy {
                let c = s.z_m - (h + dz);
                worst = Some(worst.map_or(c, |w: f64| w.min(c)));
            }
        }
    }
    worst
}

/// Checks a returned plan: the referee's clearance >= 0 (re-judged here) and the same
/// clearance found without the referee ([`brute_force_clearance`]), peak <= max step
/// height, start, goal and zero end velocities exact to [`ENDPOINT_TOL`], finite samples.
/// Returns what is wrong.
pub fn check_plan(problem: &SwingProblem, plan: &SwingPlan) -> Result<(), String> {
    let curve = plan.trajectory().curve();
    let verdict = referee::judge(curve, problem);
    if let Some(reason) = verdict.rejection(problem) {
        return Err(reason);
    }
    // The binned f2 is at least the continuous dilation, so the referee can be stricter
    // than the brute force, never laxer by more than its sampling allows (half its spacing
    // at the path's top speed); a referee that misses an obstacle is caught here.
    if let Some(c) = brute_force_clearance(problem, plan) {
        if c < -1e-9 {
            return Err(format!(
                "the path comes {:.4} m into the enlarged obstacles (brute force)",
                -c
            ));
        }
        let top_speed = plan
            .trajectory()
            .samples()
            .iter()
            .map(|s| s.vy_mps.hypot(s.vz_mps))
            .fold(0.0, f64::max);
        let sampling = 0.5 * curve.duration_s() / (referee::DENSE_SAMPLES - 1) as f64 * top_speed;
        if let Some(r) = verdict.min_clearance_m
            && r > c + sampling + 1e-9
        {
            return Err(format!(
                "the referee finds {r} m of clearance, brute force only {c} m (sampling allows {sampling} m)"
            ));
        }
    }
    if &verdict != plan.clearance() {
        return Err(format!(
            "plan carries {:?}, the referee finds {verdict:?}",
            plan.clearance()
        ));
    }
    let duration = curve.duration_s();
    if (duration - problem.timing().duration_s).abs() > ENDPOINT_TOL {
        return Err(format!(
            "duration {duration} s, the problem says {}",
            problem.timing().duration_s
        ));
    }
    let (a, b) = (curve.state(0.0), curve.state(duration));
    let checks = [
        ("start y", a.y_m, problem.start_y_m()),
        ("start z", a.z_m, 0.0),
        ("start vy", a.vy_mps, 0.0),
        ("start vz", a.vz_mps, 0.0),
        ("goal y", b.y_m, problem.goal_y_m()),
        ("goal z", b.z_m, 0.0),
        ("goal vy", b.vy_mps, 0.0),
        ("goal vz", b.vz_mps, 0.0),
    ];
    for (what, got, want) in checks {
        if (got - want).abs().is_nan() || (got - want).abs() > ENDPOINT_TOL {
            return Err(format!("{what} = {got}, expected {want}"));
        }
    }
    // The joint rates are the legs' Jacobians applied to the curve's velocities: they must
    // be the derivatives of its positions.
    let h = 1e-6 * duration;
    for i in 1..100 {
        let t = duration * f64::from(i) / 100.0;
        let (a, b, s) = (curve.state(t - h), curve.state(t + h), curve.state(t));
        for (what, v, fd) in [
            ("vy", s.vy_mps, (b.y_m - a.y_m) / (2.0 * h)),
            ("vz", s.vz_mps, (b.z_m - a.z_m) / (2.0 * h)),
        ] {
            if (v - fd).is_nan() || (v - fd).abs() > 1e-4 * fd.abs().max(1.0) {
                return Err(format!(
                    "{what} = {v} at t = {t} s, but the positions change at {fd}"
                ));
            }
        }
    }
    let samples = plan.trajectory().samples();
    if samples.len() < 2 {
        return Err("fewer than 2 samples".into());
    }
    for s in samples {
        let v = [s.t_s, s.y_m, s.z_m, s.vy_mps, s.vz_mps, s.ay_mps2, s.az_mps2];
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("non-finite sample {s:?}"));
        }
    }
    if plan.stats().solve_time_s.is_nan() || plan.stats().solve_time_s < 0.0 {
        return Err(format!("solve time {}", plan.stats().solve_time_s));
    }
    Ok(())
}

/// Whether an error is an honest "no plan" (as opposed to a bug or a bad trajectory).
pub fn is_honest_failure(err: &PlanError) -> bool {
    matches!(
        err,
        PlanError::Infeasible { .. } | PlanError::SearchExhausted { .. } | PlanError::SolverFailed { .. }
    )
}

/// Two plans are the same output.
pub fn same_plan(a: &SwingPlan, b: &SwingPlan) -> bool {
    a.backend() == b.backend()
        && a.status() == b.status()
        && a.params() == b.params()
        && a.clearance() == b.clearance()
        && a.stats().iterations == b.stats().iterations
        && a.trajectory().samples() == b.trajectory().samples()
}

/// Seeded random problems per conformance run.
pub const RANDOM_PROBLEMS: usize = 200;

/// The conformance suite as tests for the backend `$make` builds (an expression giving
/// a `SwingPlanner`). Invoke once per backend configuration, inside a module.
///
/// `conformance_suite!(make)` is the whole suite: the contract (every plan returned passes
/// [`check_plan`], every failure is honest, provably infeasible problems are `Infeasible`,
/// the same input gives the same output) and the capability a planner of this project
/// must have (every thesis experiment planned, at least 75 % of the random problems).
/// `conformance_suite!(make, contract)` is the contract alone, for baselines whose fixed
/// shape cannot meet the capability by design (their failures are then a study result).
#[macro_export]
macro_rules! conformance_suite {
    ($make:expr) => {
        $crate::conformance_suite!(@suite $make, true, 0.75);
    };
    ($make:expr, contract) => {
        // At least one plan of the 200: a planner that refuses everything is no planner.
        $crate::conformance_suite!(@suite $make, false, 1e-9);
    };
    (@suite $make:expr, $thesis_must_plan:expr, $min_solved_share:expr) => {
        use $crate::SwingPlanner as _;
        use $crate::testing as __conf;

        fn __params() -> $crate::Checked<$crate::ExoParams> {
            $crate::Checked::default()
        }

        #[test]
        fn conformance_thesis_experiments() {
            let planner = $make;
            for np in __conf::thesis_problems(&__params()) {
                match planner.plan(&np.problem) {
                    Ok(plan) => {
                        if let Err(why) = __conf::check_plan(&np.problem, &plan) {
                            panic!("{}: {why}", np.name);
                        }
                    }
                    Err(e) if $thesis_must_plan => panic!("{}: {} failed: {e}", np.name, planner.name()),
                    Err(e) => assert!(__conf::is_honest_failure(&e), "{}: {e:?}", np.name),
                }
            }
        }

        #[test]
        fn conformance_random_problems_are_sound() {
            let planner = $make;
            let problems = __conf::random_problems(&__params(), 7, __conf::RANDOM_PROBLEMS);
            let mut solved = 0;
            for np in &problems {
                match planner.plan(&np.problem) {
                    Ok(plan) => {
                        if let Err(why) = __conf::check_plan(&np.problem, &plan) {
                            panic!("{}: {why}", np.name);
                        }
                        solved += 1;
                    }
                    Err(e) => assert!(__conf::is_honest_failure(&e), "{}: {e:?}", np.name),
                }
            }
            // The thesis's curve shape clears 80 % of these (the rest put a tall box
            // within a few cm of the enlargement's reach of start or goal); a backend
            // that solves fewer than 75 % is broken.
            let share: f64 = $min_solved_share;
            assert!(
                solved as f64 >= share * problems.len() as f64,
                "{} solved only {solved} of {} random problems",
                planner.name(),
                problems.len()
            );
        }

        #[test]
        fn conformance_infeasible_problems_are_infeasible() {
            let planner = $make;
            for np in __conf::infeasible_problems(&__params()) {
                match planner.plan(&np.problem) {
                    Err($crate::PlanError::Infeasible { .. }) => {}
                    Err(e) => panic!("{}: expected Infeasible, got {e:?}", np.name),
                    Ok(plan) => panic!("{}: returned a plan {:?}", np.name, plan.params()),
                }
            }
        }

        #[test]
        fn conformance_same_input_same_output() {
            let planner = $make;
            let params = __params();
            let mut problems = __conf::thesis_problems(&params);
            problems.extend(__conf::random_problems(&params, 11, 20));
            for np in problems {
                let (a, b) = (planner.plan(&np.problem), $make.plan(&np.problem));
                match (a, b) {
                    (Ok(a), Ok(b)) => assert!(__conf::same_plan(&a, &b), "{}: outputs differ", np.name),
                    (Err(a), Err(b)) => assert_eq!(a, b, "{}", np.name),
                    (a, b) => panic!("{}: {:?} vs {:?}", np.name, a.is_ok(), b.is_ok()),
                }
            }
        }
    };
}
