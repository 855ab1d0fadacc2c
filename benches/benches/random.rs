//! Plan time per thesis experiment, per search method.

use backend_random::{Config, Method, RandomPlanner};
use criterion::{Criterion, criterion_group, criterion_main};

mod thesis;

fn plan(c: &mut Criterion) {
    for (method, label) in [
        (Method::Thesis, "thesis"),
        (Method::NelderMead, "nelder-mead"),
        (Method::ParticleSwarm, "particle-swarm"),
    ] {
        let planner = RandomPlanner::new(Config {
            method,
            ..Config::default()
        })
        .expect("valid config");
        thesis::plan_each_experiment(c, format!("backend-random/{label}"), &planner);
    }
}

criterion_group!(benches, plan);
criterion_main!(benches);
