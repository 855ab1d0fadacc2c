//! `memory.svg`: the terrain memory at each double support, bird's-eye, one panel per step
//! (world frame, cm): what the current frame sees, what is remembered, where the view
//! begins, and the true boxes outlined.

use std::path::Path;

use crate::Scenario;
use anyhow::Context;
use perception::memory::Terrain;
use plotters::prelude::*;

use super::MapSnapshot;
use crate::plots::err;

const CM: f64 = 100.0;

/// A cell's class in the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Class {
    Floor { seen_now: bool },
    Obstacle { seen_now: bool, height_cm: i32 },
    Drop,
}

impl Class {
    fn of(terrain: Terrain, age_s: f64) -> Self {
        let seen_now = age_s <= 0.0;
        match terrain {
            Terrain::Floor => Class::Floor { seen_now },
            Terrain::Obstacle(h) => Class::Obstacle {
                seen_now,
                height_cm: (f64::from(h) * CM).round() as i32,
            },
            Terrain::Drop(_) => Class::Drop,
        }
    }

    fn colour(self) -> RGBAColor {
        match self {
            Class::Floor { seen_now: true } => RGBColor(215, 215, 215).to_rgba(),
            Class::Floor { seen_now: false } => RGBColor(190, 210, 240).to_rgba(),
            Class::Obstacle { seen_now, height_cm } => {
                // Taller is darker.
                let t = (f64::from(height_cm) / 30.0).clamp(0.2, 1.0);
                let shade = |lo: f64, hi: f64| (hi - (hi - lo) * t) as u8;
                if seen_now {
                    RGBColor(shade(150.0, 250.0), shade(40.0, 170.0), 20).to_rgba()
                } else {
                    RGBColor(shade(90.0, 200.0), 40, shade(120.0, 230.0)).to_rgba()
                }
            }
            Class::Drop => RGBColor(30, 40, 120).to_rgba(),
        }
    }
}

/// Writes the panels of `snapshots` to `path`.
pub fn memory_svg(snapshots: &[MapSnapshot], scenario: &Scenario, path: &Path) -> anyhow::Result<()> {
    let columns = snapshots.len().clamp(1, 4);
    let rows = snapshots.len().div_ceil(columns).max(1);
    let (w, h) = (300u32, 520u32);
    let root = SVGBackend::new(path, (w * columns as u32, h * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (title, body) = root.split_vertically(40);
    title
        .titled(
            "Terrain memory at each double support: grey/orange seen now, blue/purple remembered, \
             green the view's near edge",
            ("sans-serif", 15),
        )
        .map_err(err)?;
    for (panel, snap) in body.split_evenly((rows, columns)).iter().zip(snapshots) {
        draw_panel(panel, snap, scenario)?;
    }
    root.present()
        .map_err(err)
        .with_context(|| format!("writing {}", path.display()))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    snap: &MapSnapshot,
    scenario: &Scenario,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let p = snap.pelvis_y_m * CM;
    let (y_lo, y_hi) = (p - 100.0, p + 260.0);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("before step {}: pelvis {:.0} cm", snap.step + 1, p),
            ("sans-serif", 13),
        )
        .margin(6)
        .x_label_area_size(25)
        .y_label_area_size(40)
        .build_cartesian_2d(-50.0..50.0, y_lo..y_hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .x_labels(5)
        .y_labels(8)
        .draw()
        .map_err(err)?;
    // Rows of cells, runs of one class merged into one rectangle.
    let cell = snap.cell_m * CM;
    let mut cells: Vec<(i64, i64, Class)> = snap
        .cells
        .iter()
        .filter(|&&(x, y, _, _)| x.abs() * CM < 50.0 && y * CM >= y_lo && y * CM < y_hi - cell)
        .map(|&(x, y, terrain, age)| {
            (
                (y * CM / cell).floor() as i64,
                (x * CM / cell).floor() as i64,
                Class::of(terrain, age),
            )
        })
        .collect();
    cells.sort_by_key(|&(j, i, _)| (j, i));
    let mut runs: Vec<(i64, i64, i64, Class)> = Vec::new();
    for (j, i, class) in cells {
        match runs.last_mut() {
            Some(r) if r.0 == j && r.2 + 1 == i && r.3 == class => r.2 = i,
            _ => runs.push((j, i, i, class)),
        }
    }
    chart
        .draw_series(runs.iter().map(|&(j, i0, i1, class)| {
            let (x0, x1) = (i0 as f64 * cell, (i1 + 1) as f64 * cell);
            let (y0, y1) = (j as f64 * cell, (j + 1) as f64 * cell);
            Rectangle::new([(x0, y0), (x1, y1)], class.colour().filled())
        }))
        .map_err(err)?;
    for b in &scenario.boxes {
        let t = b.truth();
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [
                    (t.x_range_m.0 * CM, t.distance_m * CM),
                    (t.x_range_m.1 * CM, (t.distance_m + t.length_m) * CM),
                ],
                BLACK.stroke_width(1),
            )))
            .map_err(err)?;
    }
    let line =
        |y: f64, colour: RGBColor| PathElement::new(vec![(-50.0, y), (50.0, y)], colour.stroke_width(2));
    chart
        .draw_series(std::iter::once(line(p, RGBColor(60, 60, 60))))
        .map_err(err)?;
    if let Some(v) = snap.view_starts_y_m {
        chart
            .draw_series(std::iter::once(line(v * CM, RGBColor(40, 150, 60))))
            .map_err(err)?;
    }
    Ok(())
}
