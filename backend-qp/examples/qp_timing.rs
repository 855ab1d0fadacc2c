//! Median plan time and problem size of the QP backend on the thesis experiments.
//!
//! `cargo run --release -p backend-qp --example qp_timing -- [REPEATS]`

use backend_qp::{Config, QpPlanner};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args().nth(1).map_or(Ok(200), |s| s.parse())?;
    let params = planner_api::Checked::<ExoParams>::default();
    let planner = QpPlanner::new(Config::default())?;
    for e in thesis_experiments() {
        let problem = e.problem(&params);
        let mut times = Vec::with_capacity(repeats);
        let mut last = None;
        for _ in 0..repeats {
            let t = std::time::Instant::now();
            let plan = planner.plan(&problem);
            times.push(t.elapsed().as_secs_f64());
            last = Some(plan);
        }
        times.sort_by(f64::total_cmp);
        match last {
            Some(Ok(plan)) => println!(
                "thesis-{}: median {:.0} µs, {} Clarabel iterations, {} rows, peak {:.3} m, clearance {:.4} m",
                e.name,
                times[times.len() / 2] * 1e6,
                plan.stats().iterations,
                plan.stats().extra["rows"],
                plan.peak_height_m(),
                plan.clearance().min_clearance_m.unwrap_or(f64::NAN)
            ),
            Some(Err(err)) => println!("thesis-{}: {err}", e.name),
            None => {}
        }
    }
    Ok(())
}
