//! The top-level examples, built by `cargo test` and run here as a user would run them.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use exoplan::config::{Config, LcmConfig};
use exoplan::messages;
use exoplan::pipeline::{self, GaitState};
use lcm_transport::Lcm;
use lcm_transport::official::output_within;

const RUN_TIMEOUT: Duration = Duration::from_secs(300);

/// The example binary `name`, which `cargo test` builds beside the test binaries.
fn example(name: &str) -> PathBuf {
    let deps = std::env::current_exe().unwrap();
    let path = deps
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("examples")
        .join(name);
    assert!(path.exists(), "example {name} is not built at {}", path.display());
    path
}

fn run(name: &str, args: &[&str]) -> Output {
    output_within(
        Command::new(example(name)).args(args).stdin(Stdio::null()),
        RUN_TIMEOUT,
    )
    .unwrap_or_else(|e| panic!("{name} {args:?}: {e}"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn custom_backend_plans_valor_through_the_unmodified_cli() {
    let out = run(
        "custom_backend",
        &[
            "plan",
            "--scenario",
            "scenarios/thesis-d.toml",
            "--backend",
            "valor",
            "--json",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["swing"]["backend"], "valor", "{json}");
    assert_eq!(json["swing"]["status"], "feasible", "{json}");
    // Thesis (a): the fixed mid-step peak would have to exceed the max step height.
    let out = run(
        "custom_backend",
        &[
            "plan",
            "--scenario",
            "scenarios/thesis-a.toml",
            "--backend",
            "valor",
            "--json",
        ],
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["swing"]["status"], "infeasible", "{json}");
    assert!(
        json["swing"]["reason"].as_str().unwrap().contains("VALOR"),
        "{json}"
    );
    // The built-ins are still there, and an unknown name lists valor among them.
    let out = run(
        "custom_backend",
        &[
            "plan",
            "--scenario",
            "scenarios/thesis-a.toml",
            "--backend",
            "valr",
        ],
    );
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("`valr`") && err.contains("valor") && err.contains("qp"),
        "{err}"
    );
    let out = run("custom_backend", &["config", "--print-default"]);
    assert!(text(&out.stdout).contains("[planner.valor]"));
    // The stock binary does not know it.
    let stock = output_within(
        Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args([
                "plan",
                "--scenario",
                "scenarios/thesis-a.toml",
                "--backend",
                "valor",
            ])
            .stdin(Stdio::null()),
        RUN_TIMEOUT,
    )
    .unwrap();
    assert!(!stock.status.success());
}

#[test]
fn custom_backend_benches_valor_beside_the_builtins() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap();
    let out = run(
        "custom_backend",
        &[
            "bench",
            "--suite",
            "thesis",
            "--backends",
            "valor,qp,random",
            "--jobs",
            "1",
            "--out",
            out_dir,
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    let valor_rows = csv.lines().filter(|l| l.contains(",valor,")).count();
    assert_eq!(valor_rows, 6, "{csv}");
    assert!(text(&out.stdout).contains("valor"));
}

fn write_scene(dir: &Path) -> PathBuf {
    let mut s = world::Scenario::load(Path::new("scenarios/thesis-a.toml")).unwrap();
    // A PCD file does not carry the camera's pixel pitch, so the example runs no density
    // test: the scene is rendered without flying pixels.
    s.camera.flying_pixel_share = Some(0.0);
    let path = dir.join("thesis-a.pcd");
    perception::io::write_pcd(&path, &s.render().cloud).unwrap();
    path
}

#[test]
fn embed_pipeline_matches_on_the_typed_outcome() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = write_scene(dir.path());
    let out = run("embed_pipeline", &[cloud.to_str().unwrap(), "0.2"]);
    assert!(out.status.success(), "{}{}", text(&out.stdout), text(&out.stderr));
    assert!(
        text(&out.stdout).starts_with("planned: right swing"),
        "{}",
        text(&out.stdout)
    );
    // Three points: perception's typed error, matched by the program.
    let few = dir.path().join("few.pcd");
    let tiny = perception::PointCloud::new(vec![[0.0, 0.5, 1.0], [0.1, 0.5, 1.0], [0.2, 0.5, 1.0]]);
    perception::io::write_pcd(&few, &tiny).unwrap();
    let out = run("embed_pipeline", &[few.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stdout).starts_with("perception refused the cloud"),
        "{}",
        text(&out.stdout)
    );
    // A non-finite heel is the pipeline's own error.
    let out = run("embed_pipeline", &[cloud.to_str().unwrap(), "NaN"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stdout).contains("support heel y = NaN"),
        "{}",
        text(&out.stdout)
    );
    // A file that is not a cloud.
    let junk = dir.path().join("junk.pcd");
    std::fs::write(&junk, b"not a pcd").unwrap();
    let out = run("embed_pipeline", &[junk.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot load"), "{}", text(&out.stderr));
}

#[test]
fn lcm_listener_prints_plans_and_analyses_from_a_log() {
    // A log as the node writes it: one frame's analysis, its plan, and a garbled message.
    let dir = tempfile::tempdir().unwrap();
    let scene = world::Scenario::load(Path::new("scenarios/thesis-a.toml")).unwrap();
    let config = Config::default();
    let planner = exoplan::Registry::with_builtins().build(&config.planner).unwrap();
    let out = pipeline::run(
        &scene.render().cloud,
        &GaitState::from(&scene.walker),
        config.pipeline(),
        planner.as_ref(),
    )
    .unwrap();
    let log = dir.path().join("node.lcmlog");
    let channels = LcmConfig::default();
    {
        let lcm = Lcm::new(&format!("file://{}?mode=w", log.display())).unwrap();
        lcm.publish_message(
            &channels.footholds_channel,
            &messages::analysis_to_msg(&out.analysis, 1),
        )
        .unwrap();
        lcm.publish_message(
            &channels.swing_plan_channel,
            &messages::step_to_plan_msg(&out.step, planner.name(), 2),
        )
        .unwrap();
        lcm.publish(&channels.swing_plan_channel, b"garbage").unwrap();
        lcm.publish("OTHER", b"ignored").unwrap();
    }
    let url = format!("file://{}?mode=r&speed=0", log.display());
    let run = run("lcm_listener", &["--url", &url, "--duration-s", "60"]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let stdout = text(&run.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    let right = out.analysis.tracks[1].foothold_y_m.unwrap();
    assert!(
        lines[0].starts_with("footholds")
            && lines[0].contains(&format!("right: obstacle foothold {right:.3} m")),
        "{stdout}"
    );
    let peak = out.step.planned().unwrap().plan().peak_height_m();
    assert!(
        lines[1].starts_with("swing plan  optimal (qp)") && lines[1].contains(&format!("peak {peak:.3} m")),
        "{stdout}"
    );
    assert!(
        lines[2].starts_with("undecodable message on EXO_SWING_PLAN"),
        "{stdout}"
    );
}
