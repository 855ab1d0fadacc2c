//! The `exoplan` binary end to end.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::process::{Command, Stdio};
use std::time::Duration;

use lcm_transport::official::output_within;

/// Every run of the binary is killed, failing the test, after this long.
const RUN_TIMEOUT: Duration = Duration::from_secs(300);

fn exoplan(args: &[&str]) -> std::process::Output {
    exoplan_env(args, &[])
}

fn exoplan_env(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    output_within(
        Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(args)
            .envs(env.iter().copied())
            .stdin(Stdio::null()),
        RUN_TIMEOUT,
    )
    .unwrap_or_else(|e| panic!("exoplan {args:?}: {e}"))
}

#[test]
fn print_default_then_check_it() {
    let out = exoplan(&["config", "--print-default"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("[exo]") && text.contains("foot_length_m = 0.25"));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("default.toml");
    std::fs::write(&path, &text).unwrap();
    let out = exoplan(&["config", "--check", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn check_rejects_a_bad_file_naming_key_and_value() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needles) in [
        ("[exo]\nhip_height_m = 1.5\n", &["hip_height_m", "1.5"][..]),
        ("[exo]\nknee_bend = 20\n", &["knee_bend"][..]),
        ("[exo]\nfoot_length_m = -0.25\n", &["foot_length_m", "-0.25"][..]),
        ("[exo\n", &["bad.toml"][..]),
        (
            "[joints]\nhip_min_deg = 120.0\n",
            &["[joints]", "hip_min_deg", "120", "hip_max_deg"][..],
        ),
        ("[joints]\nankle_max_deg = nan\n", &["ankle_max_deg", "NaN"][..]),
        ("[pid]\nknee_max_deg = 150.0\n", &["knee_max_deg"][..]),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, body).unwrap();
        let out = exoplan(&["config", "--check", path.to_str().unwrap()]);
        assert!(!out.status.success(), "accepted {body:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        for n in needles {
            assert!(err.contains(n), "{body:?}: error does not name {n}: {err}");
        }
    }
    let out = exoplan(&["config", "--check", "/nonexistent/exoplan.toml"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/exoplan.toml"));
}

fn shared(rel: &str) -> String {
    format!("{}/../shared/{rel}", env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> String {
    format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn plan_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["plan", "--json"];
    all.extend_from_slice(args);
    let out = exoplan(&all);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn assert_documented_keys(v: &serde_json::Value) {
    for key in ["ground", "obstacles", "tracks", "swing", "joints", "timings_s"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in [
        "normal_camera",
        "offset_m",
        "tilt_deg",
        "camera_height_m",
        "inliers",
    ] {
        assert!(v["ground"].get(key).is_some(), "missing ground.{key}");
    }
    for side in ["left", "right"] {
        for key in ["max_height_m", "min_dist_m", "foothold_y_m", "score", "verdict"] {
            assert!(
                v["tracks"][side].get(key).is_some(),
                "missing tracks.{side}.{key}"
            );
        }
    }
    for key in ["load", "voxel", "ground", "tracks", "plan", "total"] {
        assert!(v["timings_s"][key].as_f64().is_some(), "missing timings_s.{key}");
    }
}

#[test]
fn plan_json_on_every_thesis_scenario() {
    for name in ["a", "b", "c", "d", "e", "f"] {
        let v = plan_json(&["--scenario", &scenario(&format!("thesis-{name}"))]);
        assert_documented_keys(&v);
        assert_eq!(v["swing"]["status"], "optimal", "thesis-{name}: {}", v["swing"]);
        assert!(v["swing"]["clearance_m"].as_f64().is_none_or(|c| c >= 0.0));
        let swing = &v["swing"];
        for key in [
            "floor_clearance_m",
            "duration_s",
            "max_joint_rate_rad_s",
            "leg_clearance_m",
            "swing_leg",
            "support_leg",
        ] {
            assert!(swing.get(key).is_some(), "thesis-{name}: missing swing.{key}");
        }
        // The default limits and ankle: within 6 rad/s, the level sole out of the floor,
        // the legs out of the obstacles.
        let duration = swing["duration_s"].as_f64().unwrap();
        assert!(
            swing["max_joint_rate_rad_s"].as_f64().unwrap() <= 6.0,
            "thesis-{name}: {swing}"
        );
        assert!(
            swing["floor_clearance_m"].as_f64().unwrap() >= -1e-9,
            "thesis-{name}: {swing}"
        );
        assert!(
            swing["leg_clearance_m"].as_f64().unwrap() >= 0.0,
            "thesis-{name}: {swing}"
        );
        assert_eq!(swing["ankle"], "level");
        // The QP's own figures: its rows, and sub-intervals certified above the obstacle
        // exactly when the swing passes one.
        let stats = &swing["solver_stats"];
        assert!(
            stats["rows"].as_f64().is_some_and(|r| r >= 4.0),
            "thesis-{name}: {stats}"
        );
        let certified = stats["certified_intervals"].as_f64().unwrap();
        assert_eq!(
            certified >= 1.0,
            swing["clearance_m"].as_f64().is_some(),
            "thesis-{name}: {stats}, {swing}"
        );
        assert_eq!(swing["rejected_samples"], 0, "thesis-{name}");
        let q = v["joints"]["q_rad"].as_array().unwrap();
        let t = v["joints"]["t_s"].as_array().unwrap();
        assert_eq!(q.len(), t.len());
        assert_eq!(
            q.len(),
            (duration / 0.01).ceil() as usize + 1,
            "thesis-{name}: 10 ms samples"
        );
        assert_eq!(t.last().unwrap().as_f64().unwrap(), duration);
        assert_eq!(v["joints"]["names"].as_array().unwrap().len(), 6);
        assert!(
            q.iter()
                .flat_map(|r| r.as_array().unwrap())
                .all(|x| x.as_f64().is_some_and(f64::is_finite))
        );
        let obstacles = v["obstacles"].as_array().unwrap();
        assert!(!obstacles.is_empty(), "thesis-{name}");
    }
}

#[test]
fn steps_too_fast_for_the_joints_are_stretched() {
    // The Bezier's (b) and (f) exceed 6 rad/s in a 1 s swing: planned all the same,
    // stretched in time until within the limit.
    for name in ["b", "f"] {
        let v = plan_json(&[
            "--scenario",
            &scenario(&format!("thesis-{name}")),
            "--backend",
            "qp-bezier",
        ]);
        let swing = &v["swing"];
        assert_eq!(swing["status"], "optimal", "thesis-{name}: {swing}");
        assert!(
            swing["duration_s"].as_f64().unwrap() > 1.0,
            "thesis-{name} is too fast in 1 s: {swing}"
        );
        assert!(
            swing["max_joint_rate_rad_s"].as_f64().unwrap() <= 6.0,
            "thesis-{name}: {swing}"
        );
    }
}

/// A limit no step can meet: the step is infeasible (exit 0, no trajectory) and the reason
/// names the joint and the figure.
#[test]
fn a_limit_no_step_meets_is_infeasible_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needles) in [
        (
            "[joints]\nknee_max_deg = 20.0\n",
            &["knee", "outside", "20.0°"][..],
        ),
        (
            "[joints]\nmax_rate_rad_s = 1.0\n[exo]\nmax_step_duration_s = 1.5\n",
            &["rate", "above the limit 1 rad/s", "max_step_duration_s = 1.5"][..],
        ),
        (
            "[exo]\nleg_margin_m = 0.5\n",
            &["leg_margin_m = 0.5", "obstacle"][..],
        ),
    ] {
        let path = dir.path().join("limits.toml");
        std::fs::write(&path, body).unwrap();
        let v = plan_json(&[
            "--scenario",
            &scenario("thesis-a"),
            "--config",
            path.to_str().unwrap(),
        ]);
        assert_eq!(v["swing"]["status"], "infeasible", "{body:?}: {}", v["swing"]);
        assert!(v["joints"].is_null());
        let reason = v["swing"]["reason"].as_str().unwrap();
        for n in needles {
            assert!(
                reason.contains(n),
                "{body:?}: the reason does not name {n}: {reason}"
            );
        }
    }
}

/// The thesis's fixed ankle: planned with four joints, its toe's dip below the floor
/// reported, not gated.
#[test]
fn the_fixed_ankle_reports_the_floor_penetration() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fixed.toml");
    std::fs::write(&path, "[exo]\nankle = \"fixed\"\n").unwrap();
    let v = plan_json(&[
        "--scenario",
        &scenario("thesis-a"),
        "--config",
        path.to_str().unwrap(),
    ]);
    assert_eq!(v["swing"]["ankle"], "fixed");
    let floor = v["swing"]["floor_clearance_m"].as_f64().unwrap();
    assert!(
        floor < -0.05,
        "the thesis's toe dips 5-10 cm below the floor: {floor}"
    );
    assert_eq!(v["joints"]["names"].as_array().unwrap().len(), 4);
}

#[test]
fn plan_json_on_the_shared_clouds() {
    for (file, extra) in [
        ("data/synthetic/scene_r848x480_binary.pcd", &[][..]),
        ("data/synthetic/scene_r424x240_organized_nan.pcd", &[][..]),
        (
            "data/real/polylidar_d435_basement/depth_00000003_1580908154939.pcd",
            &["--backend", "random"][..],
        ),
        (
            "data/real/mosd_kinect_tabletop/test0.pcd",
            &["--swing", "left"][..],
        ),
    ] {
        let mut args = vec!["--cloud", &*Box::leak(shared(file).into_boxed_str())];
        args.extend_from_slice(extra);
        let v = plan_json(&args);
        assert_documented_keys(&v);
        let status = v["swing"]["status"].as_str().unwrap();
        if status == "optimal" || status == "feasible" {
            assert!(v["joints"]["q_rad"].is_array(), "{file}");
        } else {
            assert!(v["joints"].is_null(), "{file}: {status} but a trajectory");
        }
    }
}

#[test]
fn plan_json_from_a_depth_image() {
    let dir = "data/real/polylidar_d435_basement";
    let v = plan_json(&[
        "--depth",
        &shared(&format!("{dir}/depth_00000003_1580908154939.png")),
        "--intrinsics",
        &shared(&format!("{dir}/camera_intrinsic_rgb_424.json")),
    ]);
    assert_documented_keys(&v);
    let off = v["ground"]["offset_m"].as_f64().unwrap();
    assert!((off - 0.783).abs() < 0.01, "camera height {off}");
}

#[test]
fn a_blocked_track_gets_no_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("blocked.toml");
    std::fs::write(
        &path,
        "[walker]\nswing = \"right\"\nsupport_heel_y_m = 0.2\n[[box]]\ncenter_x_m = 0.1\nnear_y_m = 0.3\nlength_m = 0.2\nwidth_m = 0.2\nheight_m = 0.3\n",
    )
    .unwrap();
    let v = plan_json(&["--scenario", path.to_str().unwrap()]);
    assert_eq!(v["tracks"]["right"]["verdict"], "blocked");
    assert_eq!(v["swing"]["status"], "blocked");
    assert!(v["joints"].is_null());
}

#[test]
fn bad_inputs_fail_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad_pcd = dir.path().join("bad.pcd");
    std::fs::write(&bad_pcd, "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary\nabc").unwrap();
    let bad_cfg = dir.path().join("bad.toml");
    std::fs::write(&bad_cfg, "[planner]\nbackend = \"rrt\"\n").unwrap();
    let bad_scn = dir.path().join("bad_scenario.toml");
    std::fs::write(&bad_scn, "[camera]\npitch_deg = 120.0\n").unwrap();
    let far = dir.path().join("far.toml");
    std::fs::write(&far, "[walker]\nsupport_heel_y_m = 0.9\n").unwrap();
    let gait = dir.path().join("gait.toml");
    std::fs::write(&gait, "[gait]\nsource = \"remote\"\n").unwrap();
    let cases: [(Vec<&str>, &[&str]); 10] = [
        (
            vec!["plan", "--cloud", bad_pcd.to_str().unwrap()],
            &["bad.pcd", "truncated"],
        ),
        (
            vec!["plan", "--cloud", "/nonexistent/x.pcd"],
            &["/nonexistent/x.pcd"],
        ),
        (
            vec![
                "plan",
                "--cloud",
                bad_pcd.to_str().unwrap(),
                "--config",
                bad_cfg.to_str().unwrap(),
            ],
            &["rrt", "registered backends"],
        ),
        (
            vec!["plan", "--scenario", bad_scn.to_str().unwrap()],
            &["pitch_deg", "120"],
        ),
        (vec!["demo", "--backend", "teleport"], &["teleport", "qp"]),
        // The LCM processes refuse before they open the bus.
        (
            vec!["sim", "--scenario", "scenarios/thesis-a.toml", "--stall-s", "nan"],
            &["--stall-s", "NaN"],
        ),
        (
            vec!["sim", "--scenario", bad_scn.to_str().unwrap()],
            &["pitch_deg", "120"],
        ),
        (
            vec!["pid", "--scenario", far.to_str().unwrap()],
            &["far.toml", "standing"],
        ),
        (
            vec!["node", "--config", gait.to_str().unwrap()],
            &["remote", "source"],
        ),
        (
            vec!["profile", "--scenario", "scenarios/thesis-a.toml", "--runs", "0"],
            &["--runs 0"],
        ),
    ];
    for (args, needles) in cases {
        let out = exoplan(&args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        for n in needles {
            assert!(err.contains(n), "{args:?}: error does not name {n}: {err}");
        }
    }
}

#[test]
fn demo_prints_the_report_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = exoplan(&["demo", "--out", dir.path().to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("Obstacle 1 distance") && text.contains("Swing's foot final placement"),
        "{text}"
    );
    for f in ["sagittal.svg", "tracks.svg"] {
        let svg = std::fs::read_to_string(dir.path().join(f)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("(cm)"), "{f}");
    }
}

#[test]
fn scene_writes_a_cloud_that_plans() {
    let dir = tempfile::tempdir().unwrap();
    let (pcd, truth) = (dir.path().join("a.pcd"), dir.path().join("a.json"));
    let out = exoplan(&[
        "scene",
        "--scenario",
        &scenario("thesis-a"),
        "--out",
        pcd.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
        "--seed",
        "7",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    assert_eq!(t["boxes_robot_frame"].as_array().unwrap().len(), 1);
    let v = plan_json(&["--cloud", pcd.to_str().unwrap(), "--support-heel-m", "0.235"]);
    let d = v["obstacles"][0]["distance_m"].as_f64().unwrap();
    assert!((d - 0.15).abs() < 0.01, "{d}");
}

#[test]
fn bench_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = exoplan(&[
        "bench",
        "--suite",
        "random:8",
        "--backends",
        "random,qp",
        "--jobs",
        "2",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 16);
    let summary = std::fs::read_to_string(dir.path().join("summary.md")).unwrap();
    assert!(summary.contains("| random vs qp |"), "{summary}");
    for f in ["peak_height.svg", "solve_time.svg"] {
        assert!(
            std::fs::read_to_string(dir.path().join(f))
                .unwrap()
                .contains("<svg")
        );
    }
    let bad = exoplan(&[
        "bench",
        "--backends",
        "random,warp",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("warp"));
}

/// The LCM processes refuse bad setups before touching the network.
#[test]
fn lcm_processes_fail_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad_url = dir.path().join("bad-url.toml");
    std::fs::write(&bad_url, "[lcm]\nurl = \"udpm://10.1.2.3:7667\"\n").unwrap();
    let bad_node = dir.path().join("bad-node.toml");
    std::fs::write(&bad_node, "[node]\ntrajectory_lead_s = -1.0\n").unwrap();
    for (args, needles) in [
        (
            vec!["node", "--url", "udp://x"],
            &["udp://x", "unknown provider"][..],
        ),
        (
            vec!["pid", "--url", "udpm://239.255.76.67:7667?tll=1"],
            &["tll"][..],
        ),
        (
            vec!["node", "--config", bad_url.to_str().unwrap()],
            &["[lcm]", "multicast"][..],
        ),
        (
            vec!["node", "--config", bad_node.to_str().unwrap()],
            &["trajectory_lead_s", "-1"][..],
        ),
        (
            vec!["camera", "--cloud", "/nonexistent/x.pcd", "--url", "memq://"],
            &["/nonexistent/x.pcd"][..],
        ),
        (
            vec![
                "camera",
                "--scenario",
                &scenario("thesis-a"),
                "--rate-hz",
                "0",
                "--url",
                "memq://",
            ],
            &["--rate-hz"][..],
        ),
        (
            vec!["node", "--url", "memq://", "--duration-s", "-1"],
            &["--duration-s"][..],
        ),
    ] {
        let out = exoplan(&args);
        assert!(!out.status.success(), "accepted {args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err}");
        }
    }
}

/// `memq://` runs a process without a network: the node with nothing to read stops at
/// its duration, having said how it is set up.
#[test]
fn node_and_pid_run_for_their_duration_on_memq() {
    for what in ["node", "pid"] {
        let out = exoplan(&[what, "--url", "memq://", "--duration-s", "0.3"]);
        assert!(
            out.status.success(),
            "{what}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("exoplan {what}:")));
    }
}

/// Which LCM URL a process opens: `--url`, else the config's `[lcm] url`, else
/// `LCM_DEFAULT_URL`. Each level is given a URL that fails to open (a log that does not
/// exist, named in the error) or one that opens (`memq://`), so the winner shows.
#[test]
fn the_url_flag_beats_the_config_which_beats_the_environment() {
    let dir = tempfile::tempdir().unwrap();
    let missing = |who: &str| format!("file://{}/{who}.lcm", dir.path().display());
    let config = |url: &str| {
        let p = dir.path().join(format!("{}.toml", url.len()));
        std::fs::write(&p, format!("[lcm]\nurl = \"{url}\"\n")).unwrap();
        p.to_str().unwrap().to_owned()
    };
    let (memq, env_bad, config_bad, flag_bad) = (
        "memq://".to_owned(),
        missing("env"),
        missing("config"),
        missing("flag"),
    );
    let empty = dir.path().join("empty.toml");
    std::fs::write(&empty, "").unwrap();
    let empty = empty.to_str().unwrap().to_owned();
    // (config file, --url, LCM_DEFAULT_URL, the log named in the error or None for success)
    let cases: [(String, Option<&str>, &str, Option<&str>); 6] = [
        (config(&config_bad), Some(&memq), &env_bad, None),
        (config(&memq), Some(&flag_bad), &memq, Some("flag.lcm")),
        (config(&memq), None, &env_bad, None),
        (config(&config_bad), None, &memq, Some("config.lcm")),
        (empty.clone(), None, &memq, None),
        (empty.clone(), None, &env_bad, Some("env.lcm")),
    ];
    for (cfg, flag, env, fails_on) in &cases {
        let mut args = vec!["node", "--duration-s", "0.2", "--config", cfg.as_str()];
        if let Some(f) = flag {
            args.extend(["--url", f]);
        }
        let out = exoplan_env(&args, &[("LCM_DEFAULT_URL", env)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        match fails_on {
            None => assert!(
                out.status.success(),
                "{args:?} with LCM_DEFAULT_URL={env}: {stderr}"
            ),
            Some(log) => assert!(
                !out.status.success() && stderr.contains(log),
                "{args:?} with LCM_DEFAULT_URL={env} must fail on {log}: {stderr}"
            ),
        }
    }
}

/// `[planner.random] method` is no key: the backend's name chooses the search, and a file
/// that tries to is told so rather than silently overridden.
#[test]
fn a_search_method_in_the_config_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("method.toml");
    std::fs::write(
        &path,
        "[planner]\nbackend = \"random\"\n[planner.random]\nmethod = \"nelder-mead\"\n",
    )
    .unwrap();
    let out = exoplan(&["config", "--check", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("method"), "{stderr}");
}

/// A reader that went away (`exoplan ... | head`) ends the output quietly: no panic, no
/// error, for the table, the JSON and the printed default alike.
#[test]
fn a_closed_stdout_is_no_panic() {
    for args in [
        &["config", "--print-default"][..],
        &["plan", "--scenario", "scenarios/thesis-a.toml", "--json"][..],
        &["plan", "--scenario", "scenarios/thesis-a.toml"][..],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let stderr = tempfile::tempfile().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(writer)
            .stderr(stderr.try_clone().unwrap())
            .spawn()
            .unwrap();
        let started = std::time::Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if started.elapsed() > RUN_TIMEOUT {
                child.kill().unwrap();
                panic!("{args:?} did not end within {RUN_TIMEOUT:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = stderr;
        std::io::Seek::rewind(&mut stderr).unwrap();
        let err = std::io::read_to_string(&stderr).unwrap();
        assert!(
            status.success() && !err.contains("panicked"),
            "{args:?}: {status}: {err}"
        );
    }
}

/// `profile` runs the node's per-frame work and reports every stage, each one timed.
#[test]
fn profile_reports_every_stage() {
    let out = exoplan(&[
        "profile",
        "--scenario",
        "scenarios/thesis-a.toml",
        "--runs",
        "5",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], 5);
    assert_eq!(v["steps_planned"], 5, "thesis (a) plans every time: {v}");
    let stages = v["stages"].as_array().unwrap();
    let names: Vec<&str> = stages.iter().map(|s| s["stage"].as_str().unwrap()).collect();
    for want in [
        "voxel grid",
        "ground plane",
        "obstacles",
        "perception, memory fusion",
        "memory view",
        "pipeline",
    ] {
        assert!(names.contains(&want), "no stage {want}: {v}");
    }
    for s in stages {
        assert!(s["median_ms"].as_f64().unwrap() > 0.0, "{s} was not timed");
    }
}
