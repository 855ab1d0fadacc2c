//! What a walk writes: `steps.csv`, the closing table, `walk.svg` (side view of the whole
//! course: true boxes, each foot's measured path, the pelvis, the landed footprints) and
//! `footsteps.svg` (bird's-eye: tracks, boxes, numbered footprints). Axes in cm.

use std::path::Path;

use crate::Scenario;
use anyhow::Context;
use planner_api::ExoParams;
use planner_api::kinematics::Side;
use plotters::prelude::*;

use super::{Outcome, WalkReport};
use crate::plots::{err, finish};
use crate::referee::World;

const CM: f64 = 100.0;

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v:.4}"))
}

/// `steps.csv`: one row per step.
pub fn csv(report: &WalkReport) -> String {
    let mut out =
        String::from("step,side,status,support_heel_y_m,heel_y_m,peak_height_m,leg_clearance_m,plan_s\n");
    for (i, s) in report.steps.iter().enumerate() {
        out.push_str(&format!(
            "{},{},{},{:.4},{},{},{},{:.6}\n",
            i + 1,
            s.side,
            s.status,
            s.support_heel_y_m,
            opt(s.heel_y_m),
            opt(s.peak_height_m),
            opt(s.leg_clearance_m),
            s.plan_s
        ));
    }
    out
}

fn cm(v: Option<f64>) -> String {
    v.map_or("-".to_owned(), |v| format!("{:.1}", v * CM))
}

/// The line printed for a step as it is made.
pub fn step_line(i: usize, s: &super::StepRecord) -> String {
    format!(
        "step {:>2} {:<5} {:<18} heel {:>6} cm  peak {:>5} cm  leg clearance {:>5} cm  {:.1} ms",
        i + 1,
        s.side.as_str(),
        s.status,
        cm(s.heel_y_m),
        cm(s.peak_height_m),
        cm(s.leg_clearance_m),
        s.plan_s * 1e3
    )
}

/// The closing table.
pub fn table(report: &WalkReport) -> String {
    let mut out = String::from(
        "| step | side | status | support heel (cm) | landed heel (cm) | peak (cm) | leg clearance (cm) | plan (ms) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (i, s) in report.steps.iter().enumerate() {
        out.push_str(&format!(
            "| {} | {} | {} | {:.1} | {} | {} | {} | {:.1} |\n",
            i + 1,
            s.side,
            s.status,
            s.support_heel_y_m * CM,
            cm(s.heel_y_m),
            cm(s.peak_height_m),
            cm(s.leg_clearance_m),
            s.plan_s * 1e3
        ));
    }
    out.push_str(&format!(
        "\n{}{}: {} steps, {:.1} cm walked of {:.1} cm, {} penetrating ticks, least leg clearance {} cm ({} footsteps, backend {}, {})\n",
        report.outcome.as_str(),
        report.reason.as_ref().map_or(String::new(), |r| format!(" ({r})")),
        report.steps_made(),
        report.distance_m * CM,
        report.finish_y_m * CM,
        report.collisions,
        cm(report.min_leg_clearance_m),
        report.footsteps.as_str(),
        report.backend,
        if report.memory {
            format!(
                "terrain memory, odometry error up to {:.1} cm and {:.1}°",
                report.max_odometry_error_m * CM,
                report.max_heading_error_deg
            )
        } else {
            "no memory".to_owned()
        }
    ));
    out
}

fn side_colour(side: Side) -> RGBColor {
    match side {
        Side::Left => RGBColor(30, 100, 200),
        Side::Right => RGBColor(200, 50, 40),
    }
}

/// The world's y span to draw (cm).
fn y_span(report: &WalkReport, scenario: &Scenario, foot_m: f64) -> (f64, f64) {
    let mut hi = report.finish_y_m;
    for b in &scenario.boxes {
        let t = b.truth();
        hi = hi.max(t.distance_m + t.length_m);
    }
    for s in &report.steps {
        hi = hi.max(s.heel_y_m.unwrap_or(s.support_heel_y_m) + foot_m);
    }
    (-0.5 * CM, (hi + 0.2) * CM)
}

/// `walk.svg`: the side view of the whole course.
pub fn walk_svg(
    report: &WalkReport,
    scenario: &Scenario,
    exo: &ExoParams,
    path: &Path,
) -> anyhow::Result<()> {
    let world = World::new(scenario, exo);
    let (y0, y1) = y_span(report, scenario, exo.foot_length_m);
    let width = ((y1 - y0) * 8.0).clamp(900.0, 2400.0) as u32;
    // Holes and steps down that reach into a track, drawn below the floor line.
    let (inner, outer) = (exo.feet_gap_m / 2.0, exo.feet_gap_m / 2.0 + exo.foot_width_m);
    let holes: Vec<_> = scenario
        .holes
        .iter()
        .filter(|h| {
            let (x0, x1) = (h.center_x_m - h.width_m / 2.0, h.center_x_m + h.width_m / 2.0);
            (x0 < -inner && x1 > -outer) || (x1 > inner && x0 < outer)
        })
        .collect();
    let z_min = holes
        .iter()
        .map(|h| -h.depth_m * CM)
        .fold(0.0, f64::min)
        .max(-60.0)
        - 5.0;
    let root = SVGBackend::new(path, (width, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let caption = format!(
        "Walk: {}{} — {} footsteps, backend {}, {} penetrating ticks",
        report.outcome.as_str(),
        report
            .reason
            .as_ref()
            .map_or(String::new(), |r| format!(" ({r})")),
        report.footsteps.as_str(),
        report.backend,
        report.collisions
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(y0..y1, z_min..135.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("y, forward, world (cm)")
        .y_desc("z, up (cm)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(y0, 0.0), (y1, 0.0)],
            BLACK,
        )))
        .map_err(err)?;
    if !holes.is_empty() {
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(holes.iter().map(|h| {
                let (a, b) = (h.near_y_m * CM, (h.near_y_m + h.length_m) * CM);
                Rectangle::new(
                    [(a.max(y0), -h.depth_m * CM), (b.min(y1), 0.0)],
                    grey.mix(0.35).filled(),
                )
            }))
            .map_err(err)?
            .label("true hole or step down in a track")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], grey.mix(0.35).filled()));
    }
    for side in Side::BOTH {
        let colour = side_colour(side);
        let label = format!("true box on the {side} track");
        chart
            .draw_series(world.boxes(side).iter().map(|b| {
                Rectangle::new(
                    [(b.y0_m * CM, 0.0), (b.y1_m * CM, b.height_m * CM)],
                    colour.mix(0.25).filled(),
                )
            }))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.mix(0.25).filled()));
    }
    for side in Side::BOTH {
        let colour = side_colour(side);
        let pose = |p: &super::TracePoint| match side {
            Side::Left => p.left,
            Side::Right => p.right,
        };
        for (what, point, style) in [
            ("heel", 0usize, colour.stroke_width(2)),
            ("toe", 1, colour.mix(0.5).stroke_width(1)),
        ] {
            let series = report.trace.iter().map(|p| {
                let l = pose(p);
                let q = if point == 0 { l.heel } else { l.toe };
                (q.x * CM, q.y * CM)
            });
            chart
                .draw_series(LineSeries::new(series, style))
                .map_err(err)?
                .label(format!("{side} {what}, measured"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        }
        // Legs drawn at the peak of each of this side's swings.
        let mut best: Vec<super::TracePoint> = Vec::new();
        let mut lifted: Option<super::TracePoint> = None;
        for p in &report.trace {
            let z = pose(p).heel.y;
            if z > 0.02 {
                if lifted.is_none_or(|l| z > pose(&l).heel.y) {
                    lifted = Some(*p);
                }
            } else if let Some(l) = lifted.take() {
                best.push(l);
            }
        }
        best.extend(lifted);
        for p in best {
            let l = pose(&p);
            let pts = [l.hip, l.knee, l.heel, l.toe].map(|v| (v.x * CM, v.y * CM));
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.to_vec(),
                    colour.mix(0.6).stroke_width(2),
                )))
                .map_err(err)?;
        }
    }
    let pelvis = report
        .trace
        .iter()
        .map(|p| (p.left.hip.x * CM, p.left.hip.y * CM));
    chart
        .draw_series(LineSeries::new(pelvis, BLACK.stroke_width(1)))
        .map_err(err)?
        .label("pelvis")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    let foot = exo.foot_length_m;
    // Where the feet started, outlined; where each step landed, filled.
    if let Some(first) = report.trace.first() {
        for side in Side::BOTH {
            let heel = match side {
                Side::Left => first.left.heel.x,
                Side::Right => first.right.heel.x,
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(heel * CM, -3.0), ((heel + foot) * CM, -0.5)],
                    side_colour(side).stroke_width(1),
                )))
                .map_err(err)?;
        }
    }
    for s in &report.steps {
        let Some(h) = s.heel_y_m else { continue };
        let colour = side_colour(s.side);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(h * CM, -3.0), ((h + foot) * CM, -0.5)],
                colour.filled(),
            )))
            .map_err(err)?;
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(report.finish_y_m * CM, -5.0), (report.finish_y_m * CM, 85.0)],
            RGBColor(40, 150, 60).stroke_width(2),
        )))
        .map_err(err)?
        .label("finish")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(40, 150, 60)));
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight, path)
}

/// `footsteps.svg`: the bird's-eye view: tracks, boxes, numbered footprints.
pub fn footsteps_svg(
    report: &WalkReport,
    scenario: &Scenario,
    exo: &ExoParams,
    path: &Path,
) -> anyhow::Result<()> {
    let (y0, y1) = y_span(report, scenario, exo.foot_length_m);
    let height = ((y1 - y0) * 6.0).clamp(700.0, 2000.0) as u32;
    let root = SVGBackend::new(path, (700, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Footsteps, bird's-eye (world frame)", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-60.0..60.0, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x, right (cm)")
        .y_desc("y, forward (cm)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let (inner, outer) = (
        exo.feet_gap_m / 2.0 * CM,
        (exo.feet_gap_m / 2.0 + exo.foot_width_m) * CM,
    );
    for (a, b) in [(-outer, -inner), (inner, outer)] {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                RGBColor(220, 220, 220).filled(),
            )))
            .map_err(err)?;
    }
    // Holes and steps down: outlined, their depth beside them.
    for h in &scenario.holes {
        let (x0, x1) = (
            (h.center_x_m - h.width_m / 2.0) * CM,
            (h.center_x_m + h.width_m / 2.0) * CM,
        );
        let (a, b) = (
            (h.near_y_m * CM).max(y0),
            ((h.near_y_m + h.length_m) * CM).min(y1),
        );
        if a >= b {
            continue;
        }
        let grey = RGBColor(60, 60, 60);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, a), (x1, b)],
                grey.mix(0.25).filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, a), (x1, b)],
                grey.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("−{:.0} cm", h.depth_m * CM),
                (x1.min(x0 + 40.0) - 12.0, a + 2.0),
                ("sans-serif", 13),
            )))
            .map_err(err)?;
    }
    for b in &scenario.boxes {
        let t = b.truth();
        let tall = t.height_m >= exo.max_obstacle_height_m;
        let colour = if tall {
            RGBColor(90, 90, 90)
        } else {
            RGBColor(230, 140, 30)
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [
                    (t.x_range_m.0 * CM, t.distance_m * CM),
                    (t.x_range_m.1 * CM, (t.distance_m + t.length_m) * CM),
                ],
                colour.mix(0.6).filled(),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{:.0} cm", t.height_m * CM),
                (t.x_range_m.1 * CM + 1.0, (t.distance_m + t.length_m / 2.0) * CM),
                ("sans-serif", 13),
            )))
            .map_err(err)?;
    }
    let mut draw_foot = |side: Side, heel: f64, label: String| -> anyhow::Result<()> {
        let centre = match side {
            Side::Left => -(inner + outer) / 2.0,
            Side::Right => (inner + outer) / 2.0,
        };
        let w = (outer - inner) * 0.8;
        let colour = side_colour(side);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [
                    (centre - w / 2.0, heel * CM),
                    (centre + w / 2.0, (heel + exo.foot_length_m) * CM),
                ],
                colour.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label,
                (centre - 3.0, (heel + exo.foot_length_m / 2.0) * CM),
                ("sans-serif", 14).into_font().color(&colour),
            )))
            .map_err(err)?;
        Ok(())
    };
    let start = scenario.walker.start_heels();
    for side in Side::BOTH {
        draw_foot(side, start[side.index()], "0".into())?;
    }
    for (i, s) in report.steps.iter().enumerate() {
        if let Some(h) = s.heel_y_m {
            draw_foot(s.side, h, format!("{}", i + 1))?;
        }
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(-60.0, report.finish_y_m * CM), (60.0, report.finish_y_m * CM)],
            RGBColor(40, 150, 60).stroke_width(2),
        )))
        .map_err(err)?;
    root.present()
        .map_err(err)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes `walk.svg`, `footsteps.svg` and `steps.csv` into `dir`, and `memory.svg` when the
/// terrain memory planned the steps.
pub fn write(report: &WalkReport, scenario: &Scenario, exo: &ExoParams, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    walk_svg(report, scenario, exo, &dir.join("walk.svg"))?;
    footsteps_svg(report, scenario, exo, &dir.join("footsteps.svg"))?;
    if !report.map_snapshots.is_empty() {
        super::map_svg::memory_svg(&report.map_snapshots, scenario, &dir.join("memory.svg"))?;
    }
    std::fs::write(dir.join("steps.csv"), csv(report))
        .with_context(|| format!("writing {}", dir.display()))?;
    Ok(())
}

impl Outcome {
    /// The exit status of `exoplan walk`: 0 only when finished without collision.
    pub fn exit_success(self, collisions: usize) -> bool {
        self == Outcome::Finished && collisions == 0
    }
}
