//! The shared conformance suite, once per search method.

mod thesis {
    planner_api::conformance_suite!(backend_random::RandomPlanner::new(Default::default()).unwrap());
}

mod nelder_mead {
    planner_api::conformance_suite!(
        backend_random::RandomPlanner::new(backend_random::Config {
            method: backend_random::Method::NelderMead,
            ..Default::default()
        })
        .unwrap()
    );
}

mod particle_swarm {
    planner_api::conformance_suite!(
        backend_random::RandomPlanner::new(backend_random::Config {
            method: backend_random::Method::ParticleSwarm,
            ..Default::default()
        })
        .unwrap()
    );
}
