//! QP plan time per thesis experiment: both shapes, both linear solvers.

use backend_qp::{Config, LinearSolver, QpPlanner, Shape};
use criterion::{Criterion, criterion_group, criterion_main};

mod thesis;

/// The linear solvers this build has.
const SOLVERS: &[LinearSolver] = match cfg!(feature = "faer") {
    true => &[LinearSolver::Qdldl, LinearSolver::Faer],
    false => &[LinearSolver::Qdldl],
};

fn plan(c: &mut Criterion) {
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
        thesis::plan_each_experiment(c, group_name, &planner);
    }
}

criterion_group!(benches, plan);
criterion_main!(benches);
