//! QP plan time per thesis experiment: default degree, both linear solvers.

use backend_qp::{Config, LinearSolver, QpPlanner};
use criterion::{Criterion, criterion_group, criterion_main};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

fn plan(c: &mut Criterion) {
    let params = ExoParams::default();
    for solver in [LinearSolver::Qdldl, LinearSolver::Faer] {
        let planner = QpPlanner::new(Config {
            linear_solver: solver,
            ..Config::default()
        })
        .expect("valid config");
        let mut group = c.benchmark_group(format!("backend-qp/{}", solver.clarabel_name()));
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
