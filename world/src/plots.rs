//! The demo's pictures, with plotters: the sagittal view of the step (thesis fig. 3.9)
//! and the bird's-eye view of the tracks (fig. 3.8). Axes in cm.

use std::path::Path;

use anyhow::{Context, anyhow};
use planner_api::kinematics::AnkleModel;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use gait::pipeline::{PipelineOutput, Step};

/// A plotters error as an anyhow error.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// The chart in cm or any other f64 units, as every picture of exoplan draws it.
pub(crate) type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws the legend at `position` and writes the picture to `path`.
pub(crate) fn finish<'a>(
    chart: &mut Chart<'a, 'a>,
    root: &DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    position: SeriesLabelPosition,
    path: &Path,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present()
        .map_err(err)
        .with_context(|| format!("writing {}", path.display()))
}

const CM: f64 = 100.0;

/// `sagittal.svg`: legs at several instants, foot and hip paths, obstacles and f2.
pub fn sagittal(out: &PipelineOutput, path: &Path) -> anyhow::Result<()> {
    let Step::Planned(step) = &out.step else {
        return Ok(());
    };
    let (problem, plan, kinematics) = (step.problem(), step.plan(), step.kinematics());
    let caption = match kinematics.ankle {
        AnkleModel::Level => "Swing step, sagittal plane (robot frame), level ankle".to_owned(),
        AnkleModel::Fixed => format!(
            "Swing step, sagittal plane, thesis's fixed ankle: toe {:.1} cm below the floor",
            -step.report().floor_clearance_m.min(0.0) * CM
        ),
    };
    let root = SVGBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (y0, y1) = (-50.0, 90.0);
    let (z0, z1) = (-10.0, 90.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(y0..y1, z0..z1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("y, forward (cm)")
        .y_desc("z, up (cm)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(120, 120, 120);
    let orange = RGBColor(230, 140, 30);
    for (lo, hi, h) in problem.enlarged().runs() {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(lo * CM, 0.0), (hi * CM, h * CM)],
                orange.mix(0.15).filled(),
            )))
            .map_err(err)?;
    }
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (0.0, 0.0)],
            orange.mix(0.3).filled(),
        )))
        .map_err(err)?
        .label("enlarged obstacle f2")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], orange.mix(0.3).filled()));
    for (i, (lo, hi, h)) in problem.profile().runs().into_iter().enumerate() {
        let s = chart
            .draw_series(std::iter::once(Rectangle::new(
                [(lo * CM, 0.0), (hi * CM, h * CM)],
                grey.filled(),
            )))
            .map_err(err)?;
        if i == 0 {
            s.label("obstacle (perceived)")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], grey.filled()));
        }
    }
    let states = plan.trajectory().samples();
    chart
        .draw_series(LineSeries::new(
            states.iter().map(|s| (s.y_m * CM, s.z_m * CM)),
            RGBColor(80, 170, 240).stroke_width(3),
        ))
        .map_err(err)?
        .label("foot centroid path")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], RGBColor(80, 170, 240).stroke_width(3)));
    chart
        .draw_series(LineSeries::new(
            kinematics
                .poses
                .iter()
                .map(|p| (p.swing.hip.x * CM, p.swing.hip.y * CM)),
            GREEN.stroke_width(3),
        ))
        .map_err(err)?
        .label("hip path")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], GREEN.stroke_width(3)));
    let n = kinematics.poses.len();
    let picks: Vec<usize> = (0..5).map(|k| k * (n - 1) / 4).collect();
    for (j, &i) in picks.iter().enumerate() {
        let p = &kinematics.poses[i];
        for (leg, color, name) in [(&p.swing, RED, "swing leg"), (&p.support, BLUE, "support leg")] {
            let pts = [leg.hip, leg.knee, leg.heel, leg.toe].map(|v| (v.x * CM, v.y * CM));
            let s = chart
                .draw_series(LineSeries::new(
                    pts,
                    color.mix(0.4 + 0.15 * j as f64).stroke_width(2),
                ))
                .map_err(err)?;
            if j == 0 {
                s.label(name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], color.stroke_width(2)));
            }
        }
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight, path)
}

/// `tracks.svg`: floor points shaded by score, obstacle points, the chosen footholds.
pub fn tracks(
    out: &PipelineOutput,
    foot_length_m: f64,
    foot_width_m: f64,
    gap_m: f64,
    path: &Path,
) -> anyhow::Result<()> {
    let a = &out.analysis;
    let root = SVGBackend::new(path, (800, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Tracks and footholds, bird's-eye view", ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-60.0..60.0, -10.0..140.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x, right (cm)")
        .y_desc("y, forward (cm)")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(
            a.floor_robot
                .iter()
                .filter(|p| p.x.abs() < 0.6 && p.y > -0.1 && p.y < 1.4)
                .map(|p| Circle::new((p.x * CM, p.y * CM), 1, RGBColor(200, 200, 200).filled())),
        )
        .map_err(err)?
        .label("floor")
        .legend(|(x, y)| Circle::new((x + 7, y), 3, RGBColor(200, 200, 200).filled()));
    let max_score = a
        .tracks
        .iter()
        .flat_map(|t| t.scored.iter().map(|s| s.2))
        .fold(1e-12, f64::max);
    for (t, base) in a
        .tracks
        .iter()
        .zip([RGBColor(150, 60, 200), RGBColor(230, 110, 20)])
    {
        chart
            .draw_series(t.scored.iter().map(|&(x, y, s)| {
                Circle::new(
                    (x * CM, y * CM),
                    2,
                    base.mix(0.15 + 0.85 * s / max_score).filled(),
                )
            }))
            .map_err(err)?
            .label(format!("{} track, shaded by score", t.side))
            .legend(move |(x, y)| Circle::new((x + 7, y), 3, base.filled()));
    }
    chart
        .draw_series(
            a.obstacles
                .iter()
                .flat_map(|o| o.points_robot.iter().step_by(4))
                .map(|p| Circle::new((p.x * CM, p.y * CM), 1, BLACK.filled())),
        )
        .map_err(err)?
        .label("obstacle points")
        .legend(|(x, y)| Circle::new((x + 7, y), 3, BLACK.filled()));
    let green = RGBColor(20, 170, 60);
    for (k, t) in a.tracks.iter().enumerate() {
        let Some(y) = t.foothold_y_m else { continue };
        let sign = if k == 0 { -1.0 } else { 1.0 };
        let (xa, xb) = (sign * gap_m / 2.0, sign * (gap_m / 2.0 + foot_width_m));
        let s = chart
            .draw_series(std::iter::once(Rectangle::new(
                [
                    (xa.min(xb) * CM, (y - foot_length_m / 2.0) * CM),
                    (xa.max(xb) * CM, (y + foot_length_m / 2.0) * CM),
                ],
                green.stroke_width(3),
            )))
            .map_err(err)?;
        if k == 0 || a.tracks[0].foothold_y_m.is_none() {
            s.label("chosen foothold")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], green.stroke_width(2)));
        }
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight, path)
}
