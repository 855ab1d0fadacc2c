//! backend-qp against backend-random (thesis method) on the thesis experiments and on
//! seeded random problems: success, referee clearance, peak, ∫ ‖a‖² dt, solve time.
//!
//! `cargo run --release -p backend-qp --example compare -- [N_RANDOM] [SEED]`

use backend_qp::QpPlanner;
use backend_random::RandomPlanner;
use planner_api::testing::{random_problems, thesis_problems};
use planner_api::{ExoParams, SwingPlan, SwingPlanner};

/// ∫ ‖a‖² dt of the centroid, the study's smoothness metric.
fn integrated_sq_acc(plan: &SwingPlan) -> f64 {
    planner_api::metrics::curve_integrals(plan.trajectory().curve()).0
}

/// The median, NaN when there are none.
fn median(v: Vec<f64>) -> f64 {
    planner_api::metrics::quantile(&v, 0.5).unwrap_or(f64::NAN)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(1000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(42), |s| s.parse())?;
    let params = planner_api::Checked::<ExoParams>::default();
    let qp = QpPlanner::new(Default::default())?;
    let random = RandomPlanner::new(Default::default())?;
    let planners: [&dyn SwingPlanner; 2] = [&qp, &random];

    println!("| problem | backend | status | peak (cm) | clearance (mm) | ∫‖a‖² (m²/s³) | solve (µs) |");
    println!("|---|---|---|---|---|---|---|");
    for np in thesis_problems(&params) {
        for p in planners {
            match p.plan(&np.problem) {
                Ok(plan) => println!(
                    "| {} | {} | {:?} | {:.1} | {:.2} | {:.1} | {:.0} |",
                    np.name,
                    p.name(),
                    plan.status(),
                    plan.peak_height_m() * 100.0,
                    plan.clearance().min_clearance_m.map_or(f64::NAN, |c| c * 1e3),
                    integrated_sq_acc(&plan),
                    plan.stats().solve_time_s * 1e6
                ),
                Err(e) => println!("| {} | {} | {e} | | | | |", np.name, p.name()),
            }
        }
    }

    let problems = random_problems(&params, seed, n);
    let mut ok = [0usize; 2];
    let mut min_clear = [f64::INFINITY; 2];
    let mut times: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let (mut both, mut qp_lower, mut qp_smoother) = (0usize, 0usize, 0usize);
    let (mut peak_diff, mut acc_ratio) = (Vec::new(), Vec::new());
    for np in &problems {
        let plans: Vec<_> = planners.iter().map(|p| p.plan(&np.problem)).collect();
        for (i, plan) in plans.iter().enumerate() {
            if let Ok(plan) = plan {
                ok[i] += 1;
                times[i].push(plan.stats().solve_time_s);
                if let Some(c) = plan.clearance().min_clearance_m {
                    min_clear[i] = min_clear[i].min(c);
                }
            }
        }
        if let (Ok(a), Ok(b)) = (&plans[0], &plans[1]) {
            both += 1;
            qp_lower += usize::from(a.peak_height_m() <= b.peak_height_m());
            let (ia, ib) = (integrated_sq_acc(a), integrated_sq_acc(b));
            qp_smoother += usize::from(ia <= ib);
            peak_diff.push((a.peak_height_m() - b.peak_height_m()) * 100.0);
            acc_ratio.push(ia / ib);
        }
    }
    println!("\n{n} random problems (seed {seed}):");
    for (i, p) in planners.iter().enumerate() {
        println!(
            "  {}: solved {}/{n}, min referee clearance {:.2} mm, median solve {:.0} µs",
            p.name(),
            ok[i],
            min_clear[i] * 1e3,
            median(times[i].clone()) * 1e6
        );
    }
    println!(
        "  both solved {both}: qp peak lower in {qp_lower} (median qp − random {:+.1} cm), \
         qp smoother (∫‖a‖²) in {qp_smoother} (median ratio qp/random {:.2})",
        median(peak_diff),
        median(acc_ratio)
    );
    Ok(())
}
