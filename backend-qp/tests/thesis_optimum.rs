//! `qp-thesis`: the thesis's family solved exactly, against a brute-force grid and
//! against algorithm 10.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use backend_qp::{ThesisConfig, ThesisOptimum};
use planner_api::testing::{random_problems, thesis_problems};
use planner_api::traj::PolySwing;
use planner_api::{ExoParams, SwingCurve, SwingPlanner};

mod conformance {
    planner_api::conformance_suite!(backend_qp::ThesisOptimum::new(Default::default()).unwrap());
}

/// The lowest peak of the family by brute force: every mult on a 0.005 grid over what the
/// planner searches, every height on a 1 mm grid, kept when the curve clears f2 at 1000
/// instants.
fn brute_force_peak(problem: &planner_api::SwingProblem) -> Option<f64> {
    let y = problem.y_trajectory().unwrap();
    let clears = |mult: f64, h: f64| {
        let c = PolySwing::thesis(y.clone(), mult, h).unwrap();
        (1..1000).all(|i| {
            let s = c.state(y.duration_s() * f64::from(i) / 1000.0);
            problem.enlarged().height_at(s.y_m).is_none_or(|f2| s.z_m >= f2)
        })
    };
    let mut best: Option<f64> = None;
    let mut mult = 1.05;
    while mult <= 10.0 {
        // Heights from 1 mm to the max step height: the lowest that clears.
        let (mut lo, mut hi) = (0u32, (problem.max_step_height_m() * 1000.0) as u32);
        if clears(mult, f64::from(hi) / 1000.0) {
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                if clears(mult, f64::from(mid) / 1000.0) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let h = f64::from(hi) / 1000.0;
            best = Some(best.map_or(h, |b: f64| b.min(h)));
        }
        mult += 0.005;
    }
    best
}

#[test]
fn the_optimum_matches_a_brute_force_grid_on_the_thesis_experiments() {
    let planner = ThesisOptimum::new(ThesisConfig::default()).unwrap();
    for np in thesis_problems(&planner_api::Checked::<ExoParams>::default()) {
        let Some(grid) = brute_force_peak(&np.problem) else {
            assert!(planner.plan(&np.problem).is_err(), "{}", np.name);
            continue;
        };
        if np.problem.is_free() {
            continue;
        }
        let plan = planner.plan(&np.problem).unwrap();
        // The grid's height is rounded up to the millimetre.
        assert!(
            (plan.peak_height_m() - grid).abs() <= 0.001,
            "{}: qp-thesis {:.4} m, grid {grid:.3} m",
            np.name,
            plan.peak_height_m()
        );
    }
}

#[test]
fn the_optimum_is_never_above_algorithm_10() {
    let exact = ThesisOptimum::new(ThesisConfig::default()).unwrap();
    let random = backend_random::RandomPlanner::new(backend_random::Config::default()).unwrap();
    let mut problems = thesis_problems(&planner_api::Checked::<ExoParams>::default());
    problems.extend(random_problems(
        &planner_api::Checked::<ExoParams>::default(),
        3,
        200,
    ));
    let mut both = 0;
    for np in problems {
        if let (Ok(a), Ok(e)) = (random.plan(&np.problem), exact.plan(&np.problem)) {
            both += 1;
            assert!(
                e.peak_height_m() <= a.peak_height_m() + 1e-4,
                "{}: exact {:.4} m above algorithm 10's {:.4} m",
                np.name,
                e.peak_height_m(),
                a.peak_height_m()
            );
        }
    }
    assert!(both > 100, "{both}");
}

#[test]
fn the_cubic_qp_with_one_waypoint_is_the_thesis_family() {
    // `[planner.qp] shape = "cubic"`, one waypoint at qp-thesis's optimal 1/mult, zero
    // velocities: the same curve family, so the QP's lowest certified peak is qp-thesis's
    // (never below it; above only by the sub-interval certificate's slack, 1.5 mm on (a)).
    let optimum = ThesisOptimum::new(ThesisConfig::default()).unwrap();
    let mut compared = 0;
    for np in thesis_problems(&planner_api::Checked::<ExoParams>::default()) {
        if np.problem.is_free() {
            continue;
        }
        let best = optimum.plan(&np.problem).unwrap();
        let mult = best.params()["mult"];
        let qp = backend_qp::QpPlanner::new(backend_qp::Config {
            shape: backend_qp::Shape::Cubic,
            waypoints: 1,
            waypoint_fractions: vec![1.0 / mult],
            velocities: backend_qp::Velocities::Zero,
            subintervals: 64,
            ..Default::default()
        })
        .unwrap();
        let plan = qp.plan(&np.problem).unwrap();
        let (ours, theirs) = (plan.peak_height_m(), best.peak_height_m());
        assert!(
            ours >= theirs - 1e-5 && ours <= theirs + 3e-3,
            "{}: cubic QP peak {ours:.4} m, qp-thesis {theirs:.4} m at mult {mult:.3}",
            np.name
        );
        // And the curve is the thesis's at that peak.
        let thesis = PolySwing::thesis(np.problem.y_trajectory().unwrap(), mult, ours).unwrap();
        let curve = plan.trajectory().curve();
        for i in 1..100 {
            let t = curve.duration_s() * f64::from(i) / 100.0;
            assert!(
                (curve.state(t).z_m - thesis.state(t).z_m).abs() < 1e-6,
                "{} at {t}",
                np.name
            );
        }
        compared += 1;
    }
    assert_eq!(compared, 5);
}
