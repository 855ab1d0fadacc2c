//! A backend from outside the crate: the VALOR baseline of `examples/custom_backend/`,
//! registered through the public registry, selected by a config file, held to the shared
//! conformance suite, and run through the pipeline.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

#[path = "../examples/custom_backend/valor.rs"]
#[allow(dead_code)] // the example's binary uses all of it; this test, most
mod valor;

use exoplan::config::Config;
use exoplan::pipeline::{self, GaitState, Step};
use exoplan::{Backend, Registry};
use planner_api::SwingPlanner;
use planner_api::testing::thesis_problems;

/// The contract: every plan sound, every failure honest, deterministic. Not the
/// capability bar (every thesis experiment planned): the fixed shape cannot clear (b) and
/// (f) under the 40 cm limit, which `valor_fails_where_the_thesis_search_succeeds` shows.
mod conformance {
    planner_api::conformance_suite!(
        super::valor::Valor::new(super::valor::ValorSettings::default()).unwrap(),
        contract
    );
}

fn registry() -> Registry {
    let mut r = Registry::with_builtins();
    r.register(valor::backend()).unwrap();
    r
}

#[test]
fn a_backend_registered_from_outside_is_selected_by_config() {
    let r = registry();
    assert!(r.names().contains(&"valor"));
    let config = Config::from_toml(
        "[planner]\nbackend = \"valor\"\n[planner.valor]\nclearance_margin_m = 0.02\n",
        "lab.toml",
    )
    .unwrap();
    r.check(&config.planner).unwrap();
    let planner = r.build(&config.planner).unwrap();
    assert_eq!(planner.name(), "valor");
    // Its own settings type reached it: the 2 cm margin shows in the clearance.
    let default = r
        .build_named("valor", &exoplan::config::PlannerConfig::default())
        .unwrap();
    let problems = thesis_problems(&config.exo);
    let problem = &problems.iter().find(|p| p.name == "thesis-d").unwrap().problem;
    let (with, without) = (planner.plan(problem).unwrap(), default.plan(problem).unwrap());
    assert!(
        with.clearance().min_clearance_m.unwrap() >= 0.02 - 1e-9
            && without.clearance().min_clearance_m.unwrap() < 0.02,
        "{:?} vs {:?}",
        with.clearance(),
        without.clearance()
    );
    // Its section is checked like a built-in's, by its own type.
    let bad = Config::from_toml("[planner.valor]\nclearance_margin = 0.02\n", "lab.toml").unwrap();
    let err = r.check(&bad.planner).unwrap_err().to_string();
    assert!(
        err.contains("[planner.valor]") && err.contains("clearance_margin"),
        "{err}"
    );
    let bad = Config::from_toml("[planner.valor]\nsamples = 3\n", "lab.toml").unwrap();
    let err = r.check(&bad.planner).unwrap_err().to_string();
    assert!(err.contains("samples") && err.contains('3'), "{err}");
    // Printed with the defaults, and what is printed parses back.
    let printed = Config::from_toml(&r.default_toml(), "default").unwrap();
    assert!(
        r.default_toml()
            .contains("[planner.valor]\n# Settings of valor.\n# Clearance")
    );
    r.check(&printed.planner).unwrap();
    // Registering the name again is refused.
    let again = Backend::new("valor", "again", |s: valor::ValorSettings| {
        valor::Valor::new(s).map(|v| Box::new(v) as Box<dyn SwingPlanner>)
    });
    assert!(registry().register(again).is_err());
}

#[test]
fn the_pipeline_plans_thesis_d_with_the_outside_backend() {
    let r = registry();
    let scenario = world::Scenario::load(std::path::Path::new("scenarios/thesis-d.toml")).unwrap();
    let config = Config::default();
    let planner = r.build_named("valor", &config.planner).unwrap();
    let out = pipeline::run(
        &scenario.render().cloud,
        &GaitState::from(&scenario.walker),
        config.pipeline(),
        planner.as_ref(),
    )
    .unwrap();
    let Step::Planned(step) = &out.step else {
        panic!("not planned: {:?}", out.step.error())
    };
    assert_eq!(step.plan().backend(), "valor");
    // The fixed shape: the peak where the foot is halfway.
    let p = step.problem();
    let peak_t = step.plan().trajectory().curve().duration_s() / step.plan().params()["mult"];
    let y = step.plan().trajectory().curve().state(peak_t).y_m;
    assert!((y - (p.start_y_m() + p.goal_y_m()) / 2.0).abs() < 1e-9, "{y}");
}

/// VALOR is the baseline the thesis claims to improve on: with its peak fixed at mid-step
/// it cannot clear thesis (b) and (f), with the tables' footholds, under the max step height, where algorithm 10's
/// search over the peak's time can; where it plans, its peak is no lower than the
/// enlarged obstacle.
#[test]
fn valor_fails_where_the_thesis_search_succeeds() {
    let exo = Config::default().exo;
    let valor = valor::Valor::new(valor::ValorSettings::default()).unwrap();
    let random = backend_random::RandomPlanner::new(backend_random::Config::default()).unwrap();
    let mut failed = Vec::new();
    for np in thesis_problems(&exo) {
        let thesis = random.plan(&np.problem).unwrap();
        match valor.plan(&np.problem) {
            Ok(v) => {
                let top = np.problem.max_enlarged_height_on_path_m().unwrap_or(0.0);
                assert!(v.peak_height_m() >= top - 1e-9, "{}", np.name);
            }
            Err(planner_api::PlanError::Infeasible { reason }) => {
                assert!(reason.contains("above the max step height"), "{reason}");
                assert!(thesis.peak_height_m() <= exo.max_step_height_m);
                failed.push(np.name.clone());
            }
            Err(e) => panic!("{}: {e}", np.name),
        }
    }
    assert_eq!(failed, ["thesis-b", "thesis-f"]);
}
