//! What `exoplan plan` and `exoplan demo` print: the JSON document and the text report
//! shaped like the thesis's tables 3.1–3.6.

use std::fmt::Write as _;

use serde_json::{Value, json};
use world::synth::BoxTruth;

use gait::pipeline::{PipelineOutput, Step};

/// The JSON document of `exoplan plan --json` (documented in the README).
pub fn json(out: &PipelineOutput, backend: &str, load_s: f64) -> Value {
    let a = &out.analysis;
    let n = a.ground.normal;
    let tracks: serde_json::Map<String, Value> = a
        .tracks
        .iter()
        .map(|t| {
            (
                t.side.to_string(),
                json!({
                    "max_height_m": t.max_height_m,
                    "min_dist_m": t.min_dist_m,
                    "foothold_y_m": t.foothold_y_m,
                    "score": t.score,
                    "verdict": t.verdict.as_str(),
                }),
            )
        })
        .collect();
    let (swing, joints) = match &out.step {
        Step::Planned(step) => {
            let (problem, plan, kinematics, r) =
                (step.problem(), step.plan(), step.kinematics(), step.report());
            (
                json!({
                    "backend": backend,
                    "status": plan.status().as_str(),
                    "start_y_m": problem.start_y_m(),
                    "goal_y_m": problem.goal_y_m(),
                    "peak_height_m": plan.peak_height_m(),
                    "clearance_m": plan.clearance().min_clearance_m,
                    "leg_clearance_m": r.leg_clearance_m(),
                    "swing_leg": r.swing_leg,
                    "support_leg": r.support_leg,
                    "floor_clearance_m": r.floor_clearance_m,
                    "duration_s": r.duration_s,
                    "max_joint_rate_rad_s": r.max_joint_rate_rad_s,
                    "extra_margin_m": r.extra_margin_m,
                    "attempts": r.attempts,
                    "ankle": kinematics.ankle,
                    "iterations": plan.stats().iterations,
                    "solve_time_s": plan.stats().solve_time_s,
                    "rejected_samples": plan.stats().rejected_samples,
                    "solver_stats": plan.stats().extra,
                    "params": plan.params(),
                }),
                json!({
                    "names": kinematics.joints.names,
                    "t_s": kinematics.joints.t_s,
                    "q_rad": kinematics.joints.q_rad,
                    "qd_rad": kinematics.joints.qd_rad_s,
                }),
            )
        }
        Step::Blocked { verdict: v } => (
            json!({ "backend": backend, "status": v.as_str(), "reason": "the swing track has no foothold" }),
            Value::Null,
        ),
        Step::Infeasible { problem, error } => (
            json!({
                "backend": backend,
                "status": "infeasible",
                "reason": error.to_string(),
                "start_y_m": problem.as_ref().map(|p| p.start_y_m()),
                "goal_y_m": problem.as_ref().map(|p| p.goal_y_m()),
            }),
            Value::Null,
        ),
    };
    let t = a.timings;
    json!({
        "input": {
            "points": a.input_points,
            "invalid": a.invalid_points,
            "out_of_range": a.out_of_range_points,
            "voxels": a.voxels,
        },
        "ground": {
            "normal_camera": [n.x, n.y, n.z],
            "offset_m": a.ground.offset_m,
            "tilt_deg": a.frame.tilt_rad.to_degrees(),
            "camera_height_m": a.frame.camera_height_m,
            "inliers": a.ground.inliers.len(),
        },
        "obstacles": a.obstacles.iter().map(|o| json!({
            "distance_m": o.distance_m,
            "length_m": o.length_m,
            "width_m": o.width_m,
            "height_m": o.height_m,
            "tracks": o.tracks,
        })).collect::<Vec<_>>(),
        "tracks": tracks,
        "swing": swing,
        "joints": joints,
        "timings_s": {
            "load": load_s,
            "voxel": t.voxel_s,
            "ground": t.ground_s,
            "frame": t.frame_s,
            "obstacles": t.obstacles_s,
            "tracks": t.tracks_s,
            "plan": out.timings.plan_s,
            "total": out.timings.total_s,
        },
    })
}

/// The text report, like tables 3.1–3.6, with the scene's truth where it is known.
pub fn table(out: &PipelineOutput, backend: &str, truth: &[BoxTruth]) -> String {
    let a = &out.analysis;
    let mut s = String::new();
    let cm = |m: f64| format!("{:.2} cm", m * 100.0);
    let _ = writeln!(s, "| Value | Real measure | Estimated measure |");
    let _ = writeln!(s, "|---|---|---|");
    for (i, o) in a.obstacles.iter().enumerate() {
        let t = truth.iter().min_by(|x, y| {
            (x.distance_m - o.distance_m)
                .abs()
                .total_cmp(&(y.distance_m - o.distance_m).abs())
        });
        let real = |f: fn(&BoxTruth) -> f64| t.map_or("-".to_owned(), |t| cm(f(t)));
        let _ = writeln!(
            s,
            "| Obstacle {} distance | {} | {} |",
            i + 1,
            real(|t| t.distance_m),
            cm(o.distance_m)
        );
        let _ = writeln!(
            s,
            "| Obstacle {} length | {} | {} |",
            i + 1,
            real(|t| t.length_m),
            cm(o.length_m)
        );
        let _ = writeln!(
            s,
            "| Obstacle {} height | {} | {} |",
            i + 1,
            real(|t| t.height_m),
            cm(o.height_m)
        );
        let _ = writeln!(
            s,
            "| Obstacle {} width | {} | {} |",
            i + 1,
            real(|t| t.width_m),
            cm(o.width_m)
        );
    }
    let _ = writeln!(
        s,
        "| Support's foot placement (heel) | - | {} |",
        cm(out.gait.support_heel_y_m)
    );
    match &out.step {
        Step::Planned(step) => {
            let (problem, plan, r) = (step.problem(), step.plan(), step.report());
            let _ = writeln!(
                s,
                "| Swing's foot final placement (centroid) | - | {} |",
                cm(problem.goal_y_m())
            );
            for (k, v) in plan.params() {
                let shown = if k.ends_with("_m") {
                    cm(*v)
                } else {
                    format!("{v:.3}")
                };
                let _ = writeln!(s, "| {backend}: {k} | - | {shown} |");
            }
            let _ = writeln!(
                s,
                "| Peak height of the foot centroid | - | {} |",
                cm(plan.peak_height_m())
            );
            let _ = writeln!(
                s,
                "| Clearance above the enlarged obstacle | - | {} |",
                plan.clearance().min_clearance_m.map_or("no obstacle".into(), cm)
            );
            let _ = writeln!(
                s,
                "| Leg clearance, thigh, shank and sole of both legs (leg referee) | - | {} |",
                r.leg_clearance_m().map_or("no obstacle".into(), cm)
            );
            let _ = writeln!(
                s,
                "| Lowest point of the swing sole above the floor | - | {} |",
                cm(r.floor_clearance_m)
            );
            let _ = writeln!(
                s,
                "| Swing duration (fastest joint {:.2} rad/s) | - | {:.3} s |",
                r.max_joint_rate_rad_s, r.duration_s
            );
            let _ = writeln!(
                s,
                "| Number of iterations ({backend}) | - | {} |",
                plan.stats().iterations
            );
            let _ = writeln!(
                s,
                "| Execution time ({backend}) | - | {:.3} ms |",
                plan.stats().solve_time_s * 1e3
            );
        }
        Step::Blocked { verdict: v } => {
            let _ = writeln!(s, "| Swing | - | no step: the swing track is {} |", v.as_str());
        }
        Step::Infeasible { error, .. } => {
            let _ = writeln!(s, "| Swing | - | no trajectory: {error} |");
        }
    }
    let t = a.timings;
    let _ = writeln!(
        s,
        "| Execution time (CV module) | - | {:.2} ms (voxel {:.2}, plane {:.2}, frame {:.2}, obstacles {:.2}, tracks {:.2}) |",
        t.total_s * 1e3,
        t.voxel_s * 1e3,
        t.ground_s * 1e3,
        t.frame_s * 1e3,
        t.obstacles_s * 1e3,
        t.tracks_s * 1e3
    );
    let _ = writeln!(
        s,
        "| Total (cloud to joint trajectory) | - | {:.2} ms |",
        out.timings.total_s * 1e3
    );
    s
}
