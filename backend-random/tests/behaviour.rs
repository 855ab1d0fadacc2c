//! Behaviour of algorithm 10 beyond the shared suite: the free step, the trace, the
//! rejected samples and the determinism of a seed.

use backend_random::{Config, RandomPlanner};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

#[test]
fn a_free_step_takes_one_iteration_at_the_initial_height() {
    // Thesis experiment (c): 1 iteration, mult 2, 9.5 cm for the 25 cm foot.
    let c = &thesis_experiments()[2];
    let plan = RandomPlanner::new(Config::default())
        .unwrap()
        .plan(&c.problem(&planner_api::Checked::<ExoParams>::default()))
        .unwrap();
    assert_eq!(plan.stats().iterations, 1);
    assert_eq!(plan.params()["mult"], 2.0);
    assert!((plan.params()["height_m"] - 0.135 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
}

#[test]
fn the_trace_records_the_best_so_far_and_ends_feasible() {
    let a = &thesis_experiments()[0];
    let planner = RandomPlanner::new(Config::default()).unwrap();
    let (plan, trace) = planner
        .plan_with_trace(&a.problem(&planner_api::Checked::<ExoParams>::default()))
        .unwrap();
    assert_eq!(trace.len() as u64, plan.stats().iterations);
    assert!(
        trace
            .windows(2)
            .all(|w| w[1].best_clearance_m >= w[0].best_clearance_m),
        "best-so-far never worsens"
    );
    let last = trace.last().unwrap();
    assert!(last.best_clearance_m >= 0.0);
    assert_eq!(last.best_height_m, plan.params()["height_m"]);
}

#[test]
fn different_seeds_search_differently_and_breaking_limits_is_counted() {
    let a = thesis_experiments()[0].problem(&planner_api::Checked::<ExoParams>::default());
    let plans: Vec<_> = (0..20)
        .map(|seed| {
            RandomPlanner::new(Config {
                seed,
                ..Config::default()
            })
            .unwrap()
            .plan(&a)
            .unwrap()
        })
        .collect();
    let heights: std::collections::BTreeSet<u64> =
        plans.iter().map(|p| p.params()["height_m"].to_bits()).collect();
    assert!(heights.len() > 10, "seeds should change the result");
    // With σ = 0.17 m around ~0.3 m, draws above the 0.40 m limit happen and are counted.
    assert!(plans.iter().any(|p| p.stats().rejected_samples > 0));
}
