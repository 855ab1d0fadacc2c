//! The `exoplan` binary end to end.

use std::process::Command;

fn exoplan(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_exoplan"))
        .args(args)
        .output()
        .expect("run exoplan")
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
