//! `bench` on a folder of courses: every course walked with every backend and footstep
//! policy. Each finished walk is one row of `walks.csv`, written as it finishes, so an
//! interrupted study keeps what it walked and a resumed one skips it; a study splits into
//! deterministic shards by course, and shards merge into the rows of one run.

use std::collections::BTreeSet;
use std::time::Instant;

use anyhow::Context;
use gait::Policy;
use rayon::prelude::*;
use robot::config::Config;
use serde::{Deserialize, Serialize};

use super::Planners;
use super::output::quantile;
use super::shard::Shard;
use crate::Scenario;
use crate::walk::{Outcome, WalkOptions};

/// One walk of the study: one row of `walks.csv`, in its column order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WalkRow {
    /// The course.
    pub course: String,
    /// The backend.
    pub backend: String,
    /// The footstep policy.
    pub footsteps: Policy,
    /// How it ended.
    pub outcome: Outcome,
    /// Steps made.
    pub steps: usize,
    /// Penetrating controller ticks.
    pub collisions: usize,
    /// Least leg clearance from the true boxes (m).
    pub min_leg_clearance_m: Option<f64>,
    /// Pelvis travel (m).
    pub distance_m: f64,
    /// Median planning time of the walk's steps: perception to the gated trajectory (s).
    pub plan_median_s: Option<f64>,
    /// Longest planning time of a step (s).
    pub plan_max_s: Option<f64>,
    /// Wall time of the walk (s).
    pub wall_s: f64,
    /// Why it stopped.
    pub reason: Option<String>,
}

/// Which walk a row is: course, backend, policy.
pub type Key = (String, String, Policy);

impl WalkRow {
    /// Which walk it is.
    pub fn key(&self) -> Key {
        (self.course.clone(), self.backend.clone(), self.footsteps)
    }
}

/// One walk to make.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// The course's name.
    pub course: &'a str,
    /// The course.
    pub scenario: &'a Scenario,
    /// The backend.
    pub backend: &'a str,
    /// The footstep policy.
    pub policy: Policy,
}

impl Job<'_> {
    /// Which walk it is.
    pub fn key(&self) -> Key {
        (self.course.to_owned(), self.backend.to_owned(), self.policy)
    }
}

/// The walks of `shard`: every course of it with every backend and policy, in course,
/// backend, policy order.
pub fn jobs<'a>(courses: &'a [(String, Scenario)], backends: &'a [String], shard: Shard) -> Vec<Job<'a>> {
    courses
        .iter()
        .enumerate()
        .filter(|(i, _)| shard.contains(*i))
        .flat_map(|(_, (course, scenario))| {
            backends.iter().flat_map(move |backend| {
                Policy::BOTH.map(|policy| Job {
                    course,
                    scenario,
                    backend,
                    policy,
                })
            })
        })
        .collect()
}

/// Walks every job on `jobs` threads, skipping those whose key is in `done`, and hands
/// each row to `finished` as its walk ends (in completion order); returns the new rows in
/// job order. A progress bar with an ETA is drawn on a terminal when `progress`.
pub fn run(
    list: &[Job<'_>],
    done: &BTreeSet<Key>,
    config: &Config,
    planners: &Planners<'_>,
    jobs: usize,
    progress: bool,
    finished: &(dyn Fn(&WalkRow) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<Vec<WalkRow>> {
    let mut backends: Vec<&str> = list.iter().map(|j| j.backend).collect();
    backends.sort_unstable();
    backends.dedup();
    for b in backends {
        planners(b).with_context(|| format!("--backends {b}"))?;
    }
    let todo: Vec<&Job<'_>> = list.iter().filter(|j| !done.contains(&j.key())).collect();
    let bar = super::progress_bar(todo.len(), "walks", progress);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs.max(1)).build()?;
    let rows = pool.install(|| {
        todo.par_iter()
            .map(|job| {
                let row = walk(job, config, planners).with_context(|| format!("course {}", job.course))?;
                finished(&row)?;
                bar.inc(1);
                Ok(row)
            })
            .collect()
    });
    bar.finish_and_clear();
    rows
}

fn walk(job: &Job<'_>, config: &Config, planners: &Planners<'_>) -> anyhow::Result<WalkRow> {
    let planner = planners(job.backend)?;
    let started = Instant::now();
    let options = WalkOptions {
        policy: job.policy,
        ..config.gait.footstep_options(&config.memory)
    };
    let r = crate::walk::run(job.scenario, config, planner.as_ref(), options)?;
    let plans: Vec<f64> = r.steps.iter().map(|s| s.plan_s).collect();
    Ok(WalkRow {
        course: job.course.to_owned(),
        backend: job.backend.to_owned(),
        footsteps: job.policy,
        outcome: r.outcome,
        steps: r.steps_made(),
        collisions: r.collisions,
        min_leg_clearance_m: r.min_leg_clearance_m,
        distance_m: r.distance_m,
        plan_median_s: quantile(&plans, 0.5),
        plan_max_s: plans.iter().copied().reduce(f64::max),
        wall_s: started.elapsed().as_secs_f64(),
        // One line a walk in walks.csv, whatever the reason says.
        reason: r.reason.map(|w| w.replace(['\n', '\r'], " ")),
    })
}

/// The header line of `walks.csv`.
pub fn csv_header() -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    // The header of a row type with plain fields always serialises.
    let _ = w.write_record([
        "course",
        "backend",
        "footsteps",
        "outcome",
        "steps",
        "collisions",
        "min_leg_clearance_m",
        "distance_m",
        "plan_median_s",
        "plan_max_s",
        "wall_s",
        "reason",
    ]);
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default()).into_owned()
}

/// One row as a line of `walks.csv` (with its newline). Numbers are written in full (they
/// read back exactly), so a summary of the file is the summary of the run.
pub fn csv_line(row: &WalkRow) -> anyhow::Result<String> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.serialize(row)?;
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// `walks.csv`: the header and the rows sorted by course, backend and policy, so a run, its
/// shards merged and a resumed run write the same file.
pub fn csv(rows: &[WalkRow]) -> anyhow::Result<String> {
    let mut sorted: Vec<&WalkRow> = rows.iter().collect();
    sorted.sort_by_key(|r| r.key());
    let mut out = csv_header();
    for r in sorted {
        out.push_str(&csv_line(r)?);
    }
    Ok(out)
}

/// Reads `walks.csv` text (`what` names it in errors). With `torn_tail`, a last line
/// without its newline (a write the interrupt cut) is dropped instead of refused.
pub fn parse_csv(text: &str, what: &str, torn_tail: bool) -> anyhow::Result<Vec<WalkRow>> {
    let text = match text.rfind('\n') {
        Some(end) if torn_tail => &text[..=end],
        None if torn_tail => "",
        _ => text,
    };
    if text.is_empty() {
        return Ok(Vec::new());
    }
    let header = text.lines().next().unwrap_or_default();
    anyhow::ensure!(
        format!("{header}\n") == csv_header(),
        "{what}: the header `{header}` is not walks.csv's `{}`",
        csv_header().trim_end()
    );
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let mut rows = Vec::new();
    let mut keys = BTreeSet::new();
    for (i, record) in reader.deserialize::<WalkRow>().enumerate() {
        let row = record.with_context(|| format!("{what}: row {}", i + 1))?;
        anyhow::ensure!(
            keys.insert(row.key()),
            "{what}: course {} with {} and {} is there twice",
            row.course,
            row.backend,
            row.footsteps
        );
        rows.push(row);
    }
    Ok(rows)
}

/// The rows of several `walks.csv` files as one study: every walk once.
pub fn merge(parts: Vec<(String, Vec<WalkRow>)>) -> anyhow::Result<Vec<WalkRow>> {
    let mut seen: std::collections::BTreeMap<Key, String> = std::collections::BTreeMap::new();
    let mut rows = Vec::new();
    for (what, part) in parts {
        for row in part {
            if let Some(other) = seen.insert(row.key(), what.clone()) {
                anyhow::bail!(
                    "course {} with {} and {} is in both {other} and {what}: shards of one study do not overlap",
                    row.course,
                    row.backend,
                    row.footsteps
                );
            }
            rows.push(row);
        }
    }
    rows.sort_by_key(|r| r.key());
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(course: &str, policy: Policy, reason: Option<&str>) -> WalkRow {
        WalkRow {
            course: course.to_owned(),
            backend: "qp".to_owned(),
            footsteps: policy,
            outcome: if reason.is_some() {
                Outcome::Stopped
            } else {
                Outcome::Finished
            },
            steps: 7,
            collisions: 0,
            min_leg_clearance_m: reason.is_none().then_some(0.123_456_789_012_345_6),
            distance_m: 2.0 / 3.0,
            plan_median_s: Some(1e-3 / 3.0),
            plan_max_s: None,
            wall_s: 0.1 + 0.2,
            reason: reason.map(str::to_owned),
        }
    }

    #[test]
    fn rows_read_back_exactly_whatever_their_reason_says() {
        let rows = vec![
            row(
                "b",
                Policy::Greedy,
                Some("no admissible step, \"left\" foot\nin view"),
            ),
            row("a", Policy::Lookahead, None),
            row("a", Policy::Greedy, Some("")),
        ];
        let text = csv(&rows).unwrap();
        let back = parse_csv(&text, "t", false).unwrap();
        // Sorted by course, backend, policy; every number and word as it was.
        let mut sorted = rows.clone();
        sorted.sort_by_key(WalkRow::key);
        assert_eq!(
            back[0].key(),
            ("a".to_owned(), "qp".to_owned(), Policy::Lookahead)
        );
        assert_eq!(back.len(), 3);
        for (b, r) in back.iter().zip(&sorted) {
            assert_eq!(b.key(), r.key());
            assert_eq!(b.distance_m.to_bits(), r.distance_m.to_bits());
            assert_eq!(b.min_leg_clearance_m, r.min_leg_clearance_m);
            assert_eq!(
                (b.plan_median_s, b.plan_max_s, b.wall_s),
                (r.plan_median_s, r.plan_max_s, r.wall_s)
            );
        }
        // An empty reason reads back as none: both say the walk gave none.
        assert_eq!(back[1].reason, None);
        assert_eq!(back[2].reason, sorted[2].reason);
        assert_eq!(csv(&back).unwrap(), text);
    }

    #[test]
    fn a_torn_last_line_is_dropped_only_when_asked() {
        let text = csv(&[
            row("a", Policy::Lookahead, None),
            row("b", Policy::Lookahead, None),
        ])
        .unwrap();
        let torn = &text[..text.len() - 10];
        assert_eq!(parse_csv(torn, "t", true).unwrap().len(), 1);
        assert!(parse_csv(torn, "t", false).is_err());
        assert_eq!(parse_csv(&csv_header()[..5], "t", true).unwrap().len(), 0);
    }

    #[test]
    fn a_foreign_or_doubled_file_is_named() {
        let err = parse_csv("course,outcome\na,finished\n", "x.csv", false).unwrap_err();
        assert!(
            format!("{err:#}").contains("x.csv: the header `course,outcome`"),
            "{err:#}"
        );
        let one = csv_line(&row("a", Policy::Lookahead, None)).unwrap();
        let err = parse_csv(&format!("{}{one}{one}", csv_header()), "x.csv", false).unwrap_err();
        assert!(
            format!("{err:#}").contains("course a with qp and lookahead is there twice"),
            "{err:#}"
        );
        let bad = one.replace("finished", "flew");
        let err = parse_csv(&format!("{}{bad}", csv_header()), "x.csv", false).unwrap_err();
        assert!(format!("{err:#}").contains("x.csv: row 1"), "{err:#}");
        let err = merge(vec![
            ("s1".to_owned(), vec![row("a", Policy::Lookahead, None)]),
            ("s2".to_owned(), vec![row("a", Policy::Lookahead, None)]),
        ])
        .unwrap_err();
        assert!(err.to_string().contains("in both s1 and s2"), "{err}");
    }
}
