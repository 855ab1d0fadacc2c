//! The backend registry: a name in the config becomes a `Box<dyn SwingPlanner>`.
//! Adding a backend takes its crate and one entry in [`BACKENDS`].

use anyhow::{Context, bail};
use planner_api::SwingPlanner;

use crate::config::PlannerConfig;

type Build = fn(&PlannerConfig) -> anyhow::Result<Box<dyn SwingPlanner>>;

/// Known backends: name, what it is, constructor.
pub const BACKENDS: &[(&str, &str, Build)] = &[
    (
        "random",
        "the thesis's randomized search (algorithm 10), [planner.random]",
        |c| {
            let cfg = backend_random::Config {
                method: backend_random::Method::Thesis,
                ..c.random.clone()
            };
            Ok(Box::new(
                backend_random::RandomPlanner::new(cfg).context("[planner.random]")?,
            ))
        },
    ),
    (
        "nelder-mead",
        "argmin's Nelder–Mead on the same cost, [planner.random]",
        |c| {
            let cfg = backend_random::Config {
                method: backend_random::Method::NelderMead,
                ..c.random.clone()
            };
            Ok(Box::new(
                backend_random::RandomPlanner::new(cfg).context("[planner.random]")?,
            ))
        },
    ),
    (
        "particle-swarm",
        "argmin's particle swarm on the same cost, [planner.random]",
        |c| {
            let cfg = backend_random::Config {
                method: backend_random::Method::ParticleSwarm,
                ..c.random.clone()
            };
            Ok(Box::new(
                backend_random::RandomPlanner::new(cfg).context("[planner.random]")?,
            ))
        },
    ),
    ("qp", "Bezier swing as a Clarabel QP, [planner.qp]", |c| {
        Ok(Box::new(
            backend_qp::QpPlanner::new(c.qp.clone()).context("[planner.qp]")?,
        ))
    }),
];

/// The names of the known backends.
pub fn names() -> Vec<&'static str> {
    BACKENDS.iter().map(|b| b.0).collect()
}

/// Builds the backend called `name` with the settings of `config`.
pub fn build(name: &str, config: &PlannerConfig) -> anyhow::Result<Box<dyn SwingPlanner>> {
    match BACKENDS.iter().find(|b| b.0 == name) {
        Some((_, _, make)) => make(config),
        None => bail!(
            "unknown planner backend `{name}`; known backends: {}",
            names().join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_backend_builds_and_unknown_names_list_the_known() {
        let config = PlannerConfig::default();
        for name in names() {
            assert_eq!(build(name, &config).unwrap().name(), name);
        }
        let err = build("rrt-star", &config).err().unwrap().to_string();
        assert!(
            err.contains("rrt-star") && err.contains("qp") && err.contains("random"),
            "{err}"
        );
    }

    #[test]
    fn a_bad_backend_setting_is_named() {
        let mut config = PlannerConfig::default();
        config.qp.degree = 2;
        let err = format!("{:#}", build("qp", &config).err().unwrap());
        assert!(err.contains("degree") && err.contains("[planner.qp]"), "{err}");
    }
}
