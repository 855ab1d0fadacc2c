//! Success of each search method on the conformance suite's seeded random problems.
//!
//! `cargo run --release -p backend-random --example random_stats -- [N] [SEED]`

use backend_random::{Config, Method, RandomPlanner};
use planner_api::testing::random_problems;
use planner_api::{ExoParams, SwingPlanner};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(200), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(7), |s| s.parse())?;
    let params = planner_api::Checked::<ExoParams>::default();
    let problems = random_problems(&params, seed, n);
    let methods = [Method::Thesis, Method::NelderMead, Method::ParticleSwarm];
    let planners: Vec<RandomPlanner> = methods
        .iter()
        .map(|&method| {
            RandomPlanner::new(Config {
                method,
                ..Config::default()
            })
        })
        .collect::<Result<_, _>>()?;
    let mut solved = [0usize; 3];
    let mut none = 0;
    for np in &problems {
        let ok: Vec<bool> = planners.iter().map(|p| p.plan(&np.problem).is_ok()).collect();
        for (s, &o) in solved.iter_mut().zip(&ok) {
            *s += usize::from(o);
        }
        if !ok.iter().any(|&o| o) {
            none += 1;
            println!("unsolved by all: {}", np.name);
        }
    }
    for (m, s) in methods.iter().zip(solved) {
        println!("{m:?}: {s}/{n}");
    }
    println!("solved by none: {none}/{n}");
    Ok(())
}
