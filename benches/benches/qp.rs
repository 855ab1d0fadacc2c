//! QP plan time per thesis experiment: both shapes, both linear solvers.

use backend_qp::{Config, LinearSolver, QpPlanner, Shape};
use criterion::{Criterion, criterion_group, criterion_main};
use planner_api::testing::thesis_experiments;
use planner_api::{ExoParams, SwingPlanner};

/// The linear solvers this build has.
const SOLVERS: &[LinearSolver] = match cfg!(feature = "faer") {
    true => &[LinearSolver::Qdldl, LinearSolver::Faer],
    false => &[LinearSolver::Qdldl],
};

fn plan(c: &mut Criterion) {
    let params = planner_api::Checked::<ExoParams>::default();
    let cases = [Shape::Cubic, Shape::Bezier]
        .into_iter()
        .flat_map(|shape| SOLVERS.iter().map(move |&solver| (shape, solver)));
    for (shape, solver) in cases {
        let planner = QpPlanner::new(Config {
            shape,
            linear_solver: solver,
            ..Config::default()
        })
        .expect("valid config");
        let group_name = format!("backend-qp/{shape:?}/{}", solver.clarabel_name()).to_lowercase();
        let mut group = c.benchmark_group(group_name);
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
