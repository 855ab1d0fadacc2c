//! The planners' benchmark: one planner's plan time on each of the thesis's experiments.

use criterion::Criterion;
use planner_api::testing::thesis_experiments;
use planner_api::{Checked, ExoParams, SwingPlanner};

/// Times `planner` on each thesis experiment, in the criterion group `group_name`.
pub fn plan_each_experiment(c: &mut Criterion, group_name: String, planner: &dyn SwingPlanner) {
    let params = Checked::<ExoParams>::default();
    let mut group = c.benchmark_group(group_name);
    for e in thesis_experiments() {
        let problem = e.problem(&params);
        group.bench_function(format!("thesis-{}", e.name), |b| {
            b.iter(|| planner.plan(std::hint::black_box(&problem)))
        });
    }
    group.finish();
}
