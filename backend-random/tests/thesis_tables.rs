//! The thesis as a test (§3.2, tables 3.1–3.6): algorithm 10's statistics over seeds
//! beside the table's single runs, and the lowest feasible trajectory of the thesis's
//! shape as the bound our runs must respect.
//!
//! Deviations, explained:
//! - The tables report one run each; a random search's iterations vary widely over
//!   seeds, so the test asks that the thesis's count is one the search makes.
//! - The thesis's peaks come later (mult 1.76–2.41) than ours can (1.06–1.99 over the
//!   seeds): its y(t) travels from the first instant, ours after the lift-off delay of 0.3
//!   of the swing that DESIGN.md adds because without it (a), (d) and (f) have no
//!   trajectory of the shape at all. In this timing the thesis's own (mult, height) of
//!   (a), (b), (d), (e), (f) do not clear the profile (printed), so mults are not compared.
//! - Its peak heights lie below the shape's lowest feasible height in this timing for
//!   (a), (d) and (f) (by 0.3, 1.9 and 0.9 cm) and above it for (b) and (e): the lowest
//!   feasible height depends on the timing. The test pins which of the thesis's points
//!   clear in this timing (only (c)'s), asks that no run of ours is below that lowest
//!   height (its certificate is honest: a grid over mult refined to 1e-4, bisection on the
//!   height) and that the thesis's height is not above our highest run.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use backend_random::cost::{Eval, SwingCost};
use backend_random::{Config, RandomPlanner};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner, SwingProblem};

const SEEDS: u64 = 200;

/// The lowest peak of the thesis's shape that clears the enlarged profile, over a fine
/// grid of mult (bisection on the height per mult: clearance rises with the peak).
fn lowest_feasible_height_m(problem: &SwingProblem) -> f64 {
    let cost = SwingCost::new(problem, 0.0, 1.0).unwrap();
    let feasible = |mult: f64, h: f64| matches!(cost.evaluate(mult, h), Eval::Scored { clearance_m } if clearance_m >= 0.0);
    let top = problem.max_step_height_m();
    let lowest_at = |mult: f64| {
        if !feasible(mult, top) {
            return f64::INFINITY;
        }
        let (mut lo, mut hi) = (0.0, top);
        for _ in 0..40 {
            let mid = (lo + hi) / 2.0;
            if feasible(mult, mid) { hi = mid } else { lo = mid }
        }
        hi
    };
    // A grid over mult in (1, 10], then a finer one around its best.
    let coarse = (0..=900).map(|k| 1.05 + k as f64 * 0.01);
    let (best_mult, _) = coarse
        .map(|m| (m, lowest_at(m)))
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    (-100..=100)
        .map(|k| lowest_at(best_mult + k as f64 * 1e-4))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_thesis_runs_are_runs_the_search_could_make() {
    let params = planner_api::Checked::new(ExoParams {
        lift_off_delay: 0.3,
        ..ExoParams::default()
    })
    .unwrap();
    for e in thesis_experiments() {
        let problem = e.problem(&params);
        let optimum = lowest_feasible_height_m(&problem);
        let (mut iters, mut mults, mut heights) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..SEEDS {
            let plan = RandomPlanner::new(Config {
                seed,
                ..Config::default()
            })
            .unwrap()
            .plan(&problem)
            .unwrap_or_else(|err| {
                panic!(
                    "({}) seed {seed}: the thesis carried every step out: {err}",
                    e.name
                )
            });
            iters.push(plan.stats().iterations);
            mults.push(plan.params()["mult"]);
            heights.push(plan.params()["height_m"]);
        }
        let span = |v: &[f64]| {
            v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
        };
        let (it_lo, it_hi) = (*iters.iter().min().unwrap(), *iters.iter().max().unwrap());
        let (m_lo, m_hi) = span(&mults);
        let (h_lo, h_hi) = span(&heights);
        println!(
            "({}): iterations {it_lo}..{it_hi} (thesis {}), mult {m_lo:.2}..{m_hi:.2} (thesis {}), height {:.1}..{:.1} cm (thesis {:.1}), lowest feasible {:.1} cm",
            e.name,
            e.thesis_iterations,
            e.thesis_mult,
            h_lo * 100.0,
            h_hi * 100.0,
            e.thesis_height_m * 100.0,
            optimum * 100.0
        );
        let thesis_point = SwingCost::new(&problem, 0.0, 1.0)
            .unwrap()
            .evaluate(e.thesis_mult, e.thesis_height_m);
        println!("   the thesis's (mult, height) in this timing: {thesis_point:?}");
        // No run of the search beats the shape's optimum: its certificate is honest.
        assert!(
            h_lo >= optimum - 1e-6,
            "({}): a plan at {h_lo} m below the optimum {optimum} m",
            e.name
        );
        // The thesis's run is one of this search's.
        assert!(
            (it_lo..=it_hi).contains(&u64::from(e.thesis_iterations)),
            "({}): the thesis's {} iterations outside {it_lo}..{it_hi}",
            e.name,
            e.thesis_iterations
        );
        // The documented deviation, pinned: in this timing only (c)'s (the free step) of
        // the thesis's own points clears; a change of the timing that makes the others
        // clear changes this explanation too.
        let clears = matches!(thesis_point, Eval::Scored { clearance_m } if clearance_m >= 0.0);
        assert_eq!(
            clears,
            e.name == "c",
            "({}): the thesis's own point {thesis_point:?}",
            e.name
        );
        assert!(
            e.thesis_height_m <= h_hi,
            "({}): the thesis's {} m above our highest run",
            e.name,
            e.thesis_height_m
        );
    }
}
