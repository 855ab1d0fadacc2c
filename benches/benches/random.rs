//! Plan time per thesis experiment, per search method.

use backend_random::{Config, Method, RandomPlanner};
use criterion::{Criterion, criterion_group, criterion_main};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

fn plan(c: &mut Criterion) {
    let params = planner_api::Checked::<ExoParams>::default();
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
        let mut group = c.benchmark_group(format!("backend-random/{label}"));
        for e in thesis_experiments() {
            let problem = e.problem(&params);
            group.bench_function(format!("thesis-{}", e.name), |b| {
                b.iter(|| planner.plan(std::hint::black_box(&problem)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, plan);
criterion_main!(benches);
