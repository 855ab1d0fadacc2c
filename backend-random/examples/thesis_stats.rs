//! Statistics of algorithm 10 over many seeds on each thesis experiment, beside the
//! thesis's single runs (tables 3.1–3.6).
//!
//! `cargo run --release -p backend-random --example thesis_stats -- [SEEDS] [DELAY] [METHOD] [SIGMA_HEIGHT_M] [STALL_RESET] [SIGMA_MULT]`

use backend_random::{Config, Method, RandomPlanner};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

/// The `q`-quantile, NaN when there are none.
fn quantile(v: &[f64], q: f64) -> f64 {
    planner_api::metrics::quantile(v, q).unwrap_or(f64::NAN)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().map_or(Ok(1000), |s| s.parse())?;
    let delay: f64 = args.next().map_or(Ok(0.3), |s| s.parse())?;
    let method = match args.next().as_deref() {
        None | Some("thesis") => Method::Thesis,
        Some("nelder-mead") => Method::NelderMead,
        Some("particle-swarm") => Method::ParticleSwarm,
        Some(other) => return Err(format!("unknown method {other}").into()),
    };
    let sigma_height_m: f64 = args
        .next()
        .map_or(Ok(Config::default().sigma_height_m), |s| s.parse())?;
    let stall: u64 = args
        .next()
        .map_or(Ok(Config::default().stall_reset_iterations), |s| s.parse())?;
    let sigma_mult: f64 = args
        .next()
        .map_or(Ok(Config::default().sigma_mult), |s| s.parse())?;
    let params = planner_api::Checked::new(ExoParams {
        lift_off_delay: delay,
        ..ExoParams::default()
    })?;
    println!(
        "method {method:?}, lift-off delay {delay}, sigma_height {sigma_height_m} m, sigma_mult {sigma_mult}, stall reset {stall}, {seeds} seeds per experiment"
    );
    println!(
        "| exp | success | iter median | iter p95 | mult median | height median (cm) | height min (cm) | thesis: iter, mult, height (cm) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for e in thesis_experiments() {
        let problem = e.problem(&params);
        let (mut iters, mut mults, mut heights) = (Vec::new(), Vec::new(), Vec::new());
        let mut ok = 0;
        for seed in 0..seeds {
            let planner = RandomPlanner::new(Config {
                seed,
                method,
                sigma_height_m,
                sigma_mult,
                stall_reset_iterations: stall,
                ..Config::default()
            })?;
            match planner.plan(&problem) {
                Ok(plan) => {
                    ok += 1;
                    iters.push(plan.stats().iterations as f64);
                    mults.push(plan.params()["mult"]);
                    heights.push(plan.params()["height_m"] * 100.0);
                }
                Err(err) => {
                    if let planner_api::PlanError::SearchExhausted { iterations, .. } = err {
                        iters.push(iterations as f64);
                    }
                }
            }
        }
        let hmin = heights.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "| {} | {:.1} % | {} | {} | {:.2} | {:.1} | {:.1} | {}, {:.2}, {:.1} |",
            e.name,
            100.0 * ok as f64 / seeds as f64,
            quantile(&iters, 0.5),
            quantile(&iters, 0.95),
            quantile(&mults, 0.5),
            quantile(&heights, 0.5),
            hmin,
            e.thesis_iterations,
            e.thesis_mult,
            e.thesis_height_m * 100.0
        );
    }
    Ok(())
}
