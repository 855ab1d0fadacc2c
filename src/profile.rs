//! `exoplan profile`: the node's work on one frame, repeated warm in one process — the
//! previous frame's floor tried first ([`perception::FrameStream`]), the terrain memory's
//! fusion and view when `[memory] enabled`, the footstep policy, the plan, IK and every
//! gate ([`gait::choose_step`]) — with each stage's median and 95th percentile. The
//! command a lab runs on its own computer.

use std::time::Instant;

use gait::view::View;
use perception::PointCloud;
use perception::memory::Odometry;
use planner_api::SwingPlanner;
use planner_api::metrics::quantile;
use serde::Serialize;

use gait::{GaitState, Stance, choose_step};
use robot::config::Config;

/// The most runs one profile makes.
pub const MAX_RUNS: usize = 100_000;

/// One stage's wall times over the runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    /// Its name.
    pub stage: &'static str,
    /// Median (ms).
    pub median_ms: f64,
    /// 95th percentile (ms).
    pub p95_ms: f64,
}

/// What a profile measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Timed runs (after one warm-up run).
    pub runs: usize,
    /// Points in the frame.
    pub points: usize,
    /// The backend.
    pub backend: String,
    /// Runs whose step passed every gate.
    pub steps_planned: usize,
    /// Why the last run planned no step, when it did not (`status: reason`).
    pub last_refusal: Option<String>,
    /// Runs whose frame was voxelised only around the region
    /// (`[perception] crop_margin_m`).
    pub frames_cropped: usize,
    /// The stages, in pipeline order, then the whole.
    pub stages: Vec<Stage>,
}

/// Why a profile could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// `runs` is 0 or above [`MAX_RUNS`].
    #[error("--runs {0} is outside [1, {MAX_RUNS}]")]
    Runs(usize),
    /// Perception refused the frame.
    #[error("perception: {0}")]
    Perception(#[from] perception::PerceptionError),
}

/// The median and the 95th percentile of `v` (s), in ms.
fn stats(stage: &'static str, v: &[f64]) -> Stage {
    let at = |q: f64| quantile(v, q).unwrap_or(f64::NAN) * 1e3;
    Stage {
        stage,
        median_ms: at(0.5),
        p95_ms: at(0.95),
    }
}

/// Runs the node's per-frame work on `cloud` `runs` times (plus one warm-up), the walker
/// standing as `gait` says (the swing heel as far behind the pelvis as the support heel is
/// ahead).
pub fn run(
    cloud: &PointCloud,
    gait: &GaitState,
    config: &Config,
    planner: &dyn SwingPlanner,
    runs: usize,
) -> Result<Profile, ProfileError> {
    if !(1..=MAX_RUNS).contains(&runs) {
        return Err(ProfileError::Runs(runs));
    }
    let mut view = View::new(&config.memory);
    let stance = Stance {
        swing: gait.swing,
        swing_heel_y_m: -gait.support_heel_y_m,
        support_heel_y_m: gait.support_heel_y_m,
    };
    let options = config.gait.footstep_options(&config.memory);
    const STAGES: [&str; 9] = [
        "voxel grid",
        "ground plane",
        "robot frame",
        "obstacles",
        "tracks and footholds",
        "perception, memory fusion",
        "memory view",
        "step: footholds, plan, IK, gates",
        "pipeline",
    ];
    let mut times: [Vec<f64>; 9] = Default::default();
    let (mut planned, mut cropped, mut refusal) = (0, 0, None);
    let started = Instant::now();
    for k in 0..=runs {
        let t0 = Instant::now();
        let odometry = Odometry {
            pelvis_y_m: 0.0,
            yaw_rad: 0.0,
            t_s: started.elapsed().as_secs_f64(),
        };
        let frame = view.see(cloud, None, Some(odometry), config.pipeline(), &config.memory)?;
        let t1 = Instant::now();
        let analysis = view.plan_view(&frame, config.pipeline())?;
        let t2 = Instant::now();
        let chosen = choose_step(&analysis, &stance, config.pipeline(), planner, options);
        let t3 = Instant::now();
        let (s, frame_cropped) = (frame.timings, frame.cropped);
        // As the node does: the analysis's buffers hold the next frame's.
        view.recycle(frame);
        if k == 0 {
            continue;
        }
        planned += usize::from(chosen.step.is_ok());
        refusal = chosen.step.err().map(|e| format!("{}: {e}", e.status()));
        cropped += usize::from(frame_cropped);
        let row = [
            s.voxel_s,
            s.ground_s,
            s.frame_s,
            s.obstacles_s,
            s.tracks_s,
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
            (t3 - t0).as_secs_f64(),
        ];
        for (v, x) in times.iter_mut().zip(row) {
            v.push(x);
        }
    }
    Ok(Profile {
        runs,
        points: cloud.len(),
        backend: planner.name().to_owned(),
        steps_planned: planned,
        frames_cropped: cropped,
        last_refusal: refusal,
        stages: STAGES
            .iter()
            .zip(times.iter())
            .map(|(name, v)| stats(name, v))
            .collect(),
    })
}

/// The profile as a Markdown table.
pub fn table(p: &Profile) -> String {
    let mut out = format!(
        "{} points, {} runs warm, backend {}, {} of them planned a step, {} voxelised around the region only\n\n| stage | median (ms) | p95 (ms) |\n|---|---|---|\n",
        p.points, p.runs, p.backend, p.steps_planned, p.frames_cropped
    );
    if let Some(r) = &p.last_refusal {
        out.insert_str(
            out.find("\n\n").unwrap_or(out.len()),
            &format!("\nthe last run planned no step: {r}"),
        );
    }
    for s in &p.stages {
        out.push_str(&format!(
            "| {} | {:.3} | {:.3} |\n",
            s.stage, s.median_ms, s.p95_ms
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_are_the_median_and_p95_in_ms() {
        let v: Vec<f64> = (1..=100).rev().map(|i| f64::from(i) * 1e-3).collect();
        let s = stats("x", &v);
        assert!(
            (s.median_ms - 51.0).abs() < 1e-9 && (s.p95_ms - 95.0).abs() < 1e-9,
            "{s:?}"
        );
        let s = stats("y", &[2e-3]);
        assert_eq!((s.median_ms, s.p95_ms), (2.0, 2.0));
    }
}
