//! The shared conformance suite for the QP backend.

mod default {
    planner_api::conformance_suite!(backend_qp::QpPlanner::new(Default::default()).unwrap());
}

mod jerk_faer_optimized_delay {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            objective: backend_qp::Objective::Jerk,
            linear_solver: backend_qp::LinearSolver::Faer,
            delay: backend_qp::Delay::Optimize,
            zero_end_acceleration: true,
            ..Default::default()
        })
        .unwrap()
    );
}
