//! `bench` on a folder of courses: every course walked with every backend and footstep
//! policy, reported per backend and policy as finished share, steps, collisions and the
//! least leg clearance.

use std::time::Instant;

use anyhow::Context;
use gait::Policy;
use rayon::prelude::*;
use robot::config::Config;

use super::Planners;
use super::output::quantile;
use crate::Scenario;
use crate::walk::{Outcome, WalkOptions};

/// One walk of the study.
#[derive(Debug, Clone, PartialEq)]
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
    /// Why it stopped.
    pub reason: Option<String>,
    /// Wall time of the walk (s).
    pub wall_s: f64,
}

/// Walks every course with every backend and policy on `jobs` threads; rows in course,
/// backend, policy order.
pub fn run(
    courses: &[(String, Scenario)],
    config: &Config,
    planners: &Planners<'_>,
    backends: &[String],
    jobs: usize,
) -> anyhow::Result<Vec<WalkRow>> {
    for b in backends {
        planners(b).with_context(|| format!("--backends {b}"))?;
    }
    let jobs_list: Vec<(&(String, Scenario), &String, Policy)> = courses
        .iter()
        .flat_map(|c| backends.iter().flat_map(move |b| Policy::BOTH.map(|p| (c, b, p))))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs.max(1)).build()?;
    pool.install(|| {
        jobs_list
            .par_iter()
            .map(|((name, course), backend, policy)| {
                let planner = planners(backend)?;
                let started = Instant::now();
                let options = WalkOptions {
                    policy: *policy,
                    ..WalkOptions::default()
                };
                let r = crate::walk::run(course, config, planner.as_ref(), options)
                    .with_context(|| format!("course {name}"))?;
                Ok(WalkRow {
                    course: name.clone(),
                    backend: (*backend).clone(),
                    footsteps: *policy,
                    outcome: r.outcome,
                    steps: r.steps_made(),
                    collisions: r.collisions,
                    min_leg_clearance_m: r.min_leg_clearance_m,
                    distance_m: r.distance_m,
                    reason: r.reason,
                    wall_s: started.elapsed().as_secs_f64(),
                })
            })
            .collect()
    })
}

/// `walks.csv`.
pub fn csv(rows: &[WalkRow]) -> String {
    let mut out = String::from(
        "course,backend,footsteps,outcome,steps,collisions,min_leg_clearance_m,distance_m,wall_s,reason\n",
    );
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{:.4},{:.4},\"{}\"\n",
            r.course,
            r.backend,
            r.footsteps.as_str(),
            r.outcome.as_str(),
            r.steps,
            r.collisions,
            r.min_leg_clearance_m.map_or(String::new(), |c| format!("{c:.4}")),
            r.distance_m,
            r.wall_s,
            r.reason.as_deref().unwrap_or("").replace('"', "'")
        ));
    }
    out
}

/// `walks.md`: per backend and policy, and per course.
pub fn summary(rows: &[WalkRow], backends: &[String], header: &str) -> String {
    let mut out = format!(
        "# exoplan bench: walks\n\n{header}\n\n| backend | footsteps | finished | steps, median | collisions | least leg clearance (cm) | wall per walk (ms), median |\n|---|---|---|---|---|---|---|\n"
    );
    for b in backends {
        for p in Policy::BOTH {
            let mine: Vec<&WalkRow> = rows
                .iter()
                .filter(|r| &r.backend == b && r.footsteps == p)
                .collect();
            let finished = mine.iter().filter(|r| r.outcome == Outcome::Finished).count();
            let least = mine
                .iter()
                .filter_map(|r| r.min_leg_clearance_m)
                .reduce(f64::min)
                .map_or("-".to_owned(), |c| format!("{:.1}", c * 100.0));
            out.push_str(&format!(
                "| {b} | {} | {finished} / {} ({:.0} %) | {} | {} | {least} | {} |\n",
                p.as_str(),
                mine.len(),
                100.0 * finished as f64 / mine.len().max(1) as f64,
                quantile(&mine.iter().map(|r| r.steps as f64).collect::<Vec<_>>(), 0.5)
                    .map_or("-".into(), |m| format!("{m:.0}")),
                mine.iter().map(|r| r.collisions).sum::<usize>(),
                quantile(&mine.iter().map(|r| r.wall_s * 1e3).collect::<Vec<_>>(), 0.5)
                    .map_or("-".into(), |m| format!("{m:.0}")),
            ));
        }
    }
    out.push_str("\n| course | backend | footsteps | outcome | steps | distance (m) | reason |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2} | {} |\n",
            r.course,
            r.backend,
            r.footsteps.as_str(),
            r.outcome.as_str(),
            r.steps,
            r.distance_m,
            r.reason.as_deref().unwrap_or("")
        ));
    }
    out
}
