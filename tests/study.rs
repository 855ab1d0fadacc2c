//! `exoplan bench` over a folder of courses as a study that spreads and survives an
//! interrupt: its shards merged equal one run, a resumed run equals an uninterrupted one
//! and walks only what was missing, and what does not fit is refused by name.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use world::study::walks::{WalkRow, parse_csv};

/// The courses of the study: three short ones.
const COURSES: [&str; 3] = ["free-floor", "blocked-track", "one-box-right"];

fn exoplan(args: &[&str]) -> std::process::Output {
    lcm_transport::official::output_within(
        std::process::Command::new(env!("CARGO_BIN_EXE_exoplan"))
            .args(args)
            .stdin(std::process::Stdio::null()),
        Duration::from_secs(600),
    )
    .unwrap()
}

/// A folder holding the study's courses.
fn courses(dir: &Path) -> PathBuf {
    let courses = dir.join("courses");
    std::fs::create_dir_all(&courses).unwrap();
    for c in COURSES {
        std::fs::copy(
            format!("scenarios/courses/{c}.toml"),
            courses.join(format!("{c}.toml")),
        )
        .unwrap();
    }
    courses
}

/// `bench` over `suite` into `out`, with `extra` arguments; single-frame walks keep it short.
fn bench_args<'a>(suite: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "bench",
        "--suite",
        suite,
        "--backends",
        "qp",
        "--no-memory",
        "--jobs",
        "1",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    args
}

fn bench(suite: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let run = exoplan(&bench_args(suite.to_str().unwrap(), out.to_str().unwrap(), extra));
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    run
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// The rows of `dir`'s walks.csv.
fn rows(dir: &Path) -> Vec<WalkRow> {
    parse_csv(&read(&dir.join("walks.csv")), "walks.csv", false).unwrap()
}

/// The rows without what is measured by the clock.
fn untimed(rows: &[WalkRow]) -> Vec<WalkRow> {
    rows.iter()
        .map(|r| WalkRow {
            plan_median_s: None,
            plan_max_s: None,
            wall_s: 0.0,
            ..r.clone()
        })
        .collect()
}

/// The lines of a CSV text after its header.
fn body(text: &str) -> Vec<&str> {
    text.lines().skip(1).collect()
}

#[test]
fn shards_merged_are_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let suite = courses(dir.path());
    let whole = dir.path().join("whole");
    bench(&suite, &whole, &[]);
    let all = rows(&whole);
    assert_eq!(all.len(), COURSES.len() * 2, "every course with both policies");
    let shards: Vec<PathBuf> = (1..=2).map(|k| dir.path().join(format!("shard-{k}"))).collect();
    for (k, out) in shards.iter().enumerate() {
        bench(&suite, out, &["--shard", &format!("{}/2", k + 1)]);
    }
    // Disjoint, by course: 2 courses in the first shard, 1 in the second.
    let parts: Vec<Vec<WalkRow>> = shards.iter().map(|s| rows(s)).collect();
    assert_eq!((parts[0].len(), parts[1].len()), (4, 2));
    assert!(
        parts[0]
            .iter()
            .all(|a| parts[1].iter().all(|b| a.course != b.course))
    );
    let merged = dir.path().join("merged");
    let mut args = vec!["bench", "merge"];
    let names: Vec<String> = shards.iter().rev().map(|s| s.display().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let run = exoplan(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // The merged file is the shards' rows, byte for byte, sorted as one run sorts them.
    let text = read(&merged.join("walks.csv"));
    let mut lines: Vec<String> = shards
        .iter()
        .flat_map(|s| {
            body(&read(&s.join("walks.csv")))
                .into_iter()
                .map(str::to_owned)
                .collect::<Vec<_>>()
        })
        .collect();
    lines.sort_by_key(|l| {
        let r = parse_csv(
            &format!("{}{l}\n", world::study::walks::csv_header()),
            "line",
            false,
        )
        .unwrap();
        r[0].key()
    });
    assert_eq!(body(&text), lines);
    // And the single run's walks, all but the clock.
    assert_eq!(untimed(&rows(&merged)), untimed(&all));
    // The summary counts the same walks.
    let summary = read(&merged.join("walks.md"));
    let finished = all
        .iter()
        .filter(|r| r.footsteps == gait::Policy::Lookahead && r.outcome == world::walk::Outcome::Finished)
        .count();
    assert!(
        summary.contains(&format!("| qp | lookahead | {finished} / {}: ", COURSES.len())),
        "{summary}"
    );
    assert!(merged.join("finished.svg").exists());
    // A shard of another study (another seed) is refused, by what differs.
    let seeded = dir.path().join("seeded");
    bench(&suite, &seeded, &["--shard", "2/2", "--seed", "9"]);
    let run = exoplan(&[
        "bench",
        "merge",
        shards[0].to_str().unwrap(),
        seeded.to_str().unwrap(),
        "--out",
        dir.path().join("mixed").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && err.contains("seed 1 there, 9 here"),
        "{err}"
    );
    // A shard missing, or given twice, is named.
    for (dirs, says) in [
        (vec![&shards[0]], "shard 2/2 is missing"),
        (
            vec![&shards[0], &shards[0], &shards[1]],
            "shard 1/2 is there twice",
        ),
    ] {
        let mut args = vec!["bench".to_owned(), "merge".to_owned()];
        args.extend(dirs.iter().map(|d| d.display().to_string()));
        args.extend(["--out".to_owned(), dir.path().join("bad").display().to_string()]);
        let run = exoplan(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && err.contains(says), "{says}: {err}");
    }
}

#[test]
fn a_resumed_study_walks_only_what_the_interrupt_left() {
    let dir = tempfile::tempdir().unwrap();
    let suite = courses(dir.path());
    let whole = dir.path().join("whole");
    bench(&suite, &whole, &[]);
    let all = rows(&whole);
    // An interrupt as the disk keeps it: two walks written, the third cut mid-line.
    let cut = dir.path().join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(whole.join("study.toml"), cut.join("study.toml")).unwrap();
    let text = read(&whole.join("walks.csv"));
    let lines: Vec<&str> = text.lines().collect();
    let torn = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[3],
        lines[1],
        &lines[5][..lines[5].len() / 2]
    );
    std::fs::write(cut.join("walks.partial.csv"), torn).unwrap();
    let run = bench(&suite, &cut, &["--resume"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("resuming: 2 of 6 walks"), "{err}");
    assert!(!cut.join("walks.partial.csv").exists());
    let resumed = read(&cut.join("walks.csv"));
    // The kept walks were not walked again: their rows, clock included, are the old ones.
    for kept in [lines[1], lines[3]] {
        assert!(body(&resumed).contains(&kept), "{kept} not kept in {resumed}");
    }
    assert_eq!(untimed(&rows(&cut)), untimed(&all));
    // Resuming a finished study walks nothing and changes nothing.
    let again = bench(&suite, &cut, &["--resume"]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("resuming: 6 of 6 walks"));
    assert_eq!(read(&cut.join("walks.csv")), resumed);
    // Another study in the same folder is refused, by what differs.
    let other = exoplan(&bench_args(
        suite.to_str().unwrap(),
        cut.to_str().unwrap(),
        &["--resume", "--shard", "1/2"],
    ));
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        !other.status.success() && err.contains("shard 1/1 there, 1/2 here"),
        "{err}"
    );
    // Walks with no study.toml beside them are of an unknown study: not resumed.
    std::fs::remove_file(cut.join("study.toml")).unwrap();
    let unknown = exoplan(&bench_args(
        suite.to_str().unwrap(),
        cut.to_str().unwrap(),
        &["--resume"],
    ));
    let err = String::from_utf8_lossy(&unknown.stderr);
    assert!(
        !unknown.status.success() && err.contains("no study.toml"),
        "{err}"
    );
    assert_eq!(
        read(&cut.join("walks.csv")),
        resumed,
        "the walks are left as they were"
    );
    // A backend named twice would walk every course twice.
    let twice = exoplan(&[
        "bench",
        "--suite",
        suite.to_str().unwrap(),
        "--backends",
        "qp,qp",
        "--out",
        dir.path().join("twice").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(!twice.status.success() && err.contains("names qp twice"), "{err}");
}

/// A real interrupt: SIGINT once the first walk is on disk; the resumed run ends as an
/// uninterrupted one.
#[test]
fn an_interrupted_study_resumes_to_the_same_walks() {
    let dir = tempfile::tempdir().unwrap();
    let suite = courses(dir.path());
    let out = dir.path().join("study");
    let args = bench_args(suite.to_str().unwrap(), out.to_str().unwrap(), &[]);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_exoplan"))
        .args(&args)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let partial = out.join("walks.partial.csv");
    let deadline = Instant::now() + Duration::from_secs(300);
    while std::fs::read_to_string(&partial).map_or(0, |t| t.lines().count()) < 2
        && !out.join("walks.csv").exists()
    {
        assert!(Instant::now() < deadline, "no walk written in 300 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let _ = child.wait();
    // The interrupt came between walks: some on disk, not all (a walk takes 50 ms or more,
    // the poll 5 ms).
    let written = read(&partial).lines().count() - 1;
    assert!(
        !out.join("walks.csv").exists() && (1..6).contains(&written),
        "the interrupt did not land mid-study: {written} walks written"
    );
    bench(&suite, &out, &["--resume"]);
    let whole = dir.path().join("whole");
    bench(&suite, &whole, &[]);
    assert_eq!(untimed(&rows(&out)), untimed(&rows(&whole)));
}

/// Generated courses walk as their certificates say: every finishable one finishes, with
/// no collision, and every impassable one stops.
#[test]
fn generated_courses_end_as_their_certificates_say() {
    let dir = tempfile::tempdir().unwrap();
    let courses = dir.path().join("courses");
    let run = exoplan(&[
        "courses",
        "generate",
        "--count",
        "6",
        "--seed",
        "5",
        "--impassable-share",
        "0.3",
        "--out",
        courses.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let certificates: serde_json::Value =
        serde_json::from_str(&read(&courses.join("certificates.json"))).unwrap();
    let certificates = certificates.as_array().unwrap();
    assert_eq!(certificates.len(), 6);
    let out = dir.path().join("study");
    let args = bench_args(courses.to_str().unwrap(), out.to_str().unwrap(), &[]);
    let run = exoplan(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let walks = rows(&out);
    assert_eq!(walks.len(), 12);
    let mut impassable = 0;
    for c in certificates {
        let name = c["course"].as_str().unwrap();
        let finishable = c["finishable"].as_bool().unwrap();
        impassable += usize::from(!finishable);
        assert!(std::path::Path::new(&courses.join(format!("{name}.toml"))).exists());
        for w in walks.iter().filter(|w| w.course == name) {
            assert_eq!(w.collisions, 0, "{name}: {w:?}");
            let finished = w.outcome == world::walk::Outcome::Finished;
            assert_eq!(finished, finishable, "{name} ({}): {w:?}", c["why"]);
        }
    }
    assert!(
        impassable > 0 && impassable < 6,
        "{impassable} impassable: the test sees both kinds"
    );
}
