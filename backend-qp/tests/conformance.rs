//! The shared conformance suite for the QP backend.

mod default {
    planner_api::conformance_suite!(backend_qp::QpPlanner::new(Default::default()).unwrap());
}

mod bezier {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            shape: backend_qp::Shape::Bezier,
            ..Default::default()
        })
        .unwrap()
    );
}

/// faer where this build has it (the `faer` feature), else QDLDL: the jerk objective and
/// the optimised delay are tested either way.
const FAER_IF_BUILT: backend_qp::LinearSolver = match cfg!(feature = "faer") {
    true => backend_qp::LinearSolver::Faer,
    false => backend_qp::LinearSolver::Qdldl,
};

mod bezier_jerk_faer_optimized_delay {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            shape: backend_qp::Shape::Bezier,
            objective: backend_qp::Objective::Jerk,
            linear_solver: super::FAER_IF_BUILT,
            delay: backend_qp::Delay::Optimize,
            zero_end_acceleration: true,
            ..Default::default()
        })
        .unwrap()
    );
}

mod cubic_jerk_faer_optimized_delay {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            objective: backend_qp::Objective::Jerk,
            linear_solver: super::FAER_IF_BUILT,
            delay: backend_qp::Delay::Optimize,
            ..Default::default()
        })
        .unwrap()
    );
}

mod cubic_seven_free {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            waypoints: 7,
            velocities: backend_qp::Velocities::Free,
            ..Default::default()
        })
        .unwrap()
    );
}

// The thesis's curve at mult = 2: a contract only, it cannot clear (a) or (b).
mod cubic_one_waypoint_zero_velocities {
    planner_api::conformance_suite!(
        backend_qp::QpPlanner::new(backend_qp::Config {
            waypoints: 1,
            velocities: backend_qp::Velocities::Zero,
            ..Default::default()
        })
        .unwrap(),
        contract
    );
}
