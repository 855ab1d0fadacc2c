//! The study's outputs: `results.csv`, `summary.md` and SVG plots.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

pub use planner_api::metrics::quantile;

use crate::plots::{err, finish};

use super::Row;

fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x:.6}"))
}

/// `results.csv`: one row per scenario × backend.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "scenario,backend,status,clearance_m,leg_clearance_m,floor_clearance_m,duration_s,max_joint_rate_rad_s,controller_refuses,peak_m,step_length_m,path_length_m,int_sq_acc,int_sq_jerk,iterations,solve_time_s,step_time_s,reason\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.scenario,
            r.backend,
            r.status,
            cell(r.clearance_m),
            cell(r.leg_clearance_m),
            cell(r.floor_clearance_m),
            cell(r.duration_s),
            cell(r.max_joint_speed_rad_s),
            r.controller_refuses.map_or_else(String::new, |b| b.to_string()),
            cell(r.peak_m),
            cell(r.step_length_m),
            cell(r.path_length_m),
            cell(r.int_sq_acc),
            cell(r.int_sq_jerk),
            r.iterations.map_or_else(String::new, |i| i.to_string()),
            cell(r.solve_time_s),
            cell(r.step_time_s),
            r.reason
                .as_deref()
                .map_or_else(String::new, |w| format!("\"{}\"", w.replace('"', "'")))
        );
    }
    s
}

type Metric = (&'static str, fn(&Row) -> Option<f64>, f64, &'static str);

const METRICS: [Metric; 13] = [
    ("clearance", |r| r.clearance_m, 100.0, "cm"),
    ("leg clearance", |r| r.leg_clearance_m, 100.0, "cm"),
    (
        "floor clearance of the swing sole",
        |r| r.floor_clearance_m,
        100.0,
        "cm",
    ),
    ("swing duration", |r| r.duration_s, 1.0, "s"),
    ("peak height", |r| r.peak_m, 100.0, "cm"),
    ("step length", |r| r.step_length_m, 100.0, "cm"),
    ("path length", |r| r.path_length_m, 100.0, "cm"),
    ("∫‖a‖² dt", |r| r.int_sq_acc, 1.0, "m²/s³"),
    ("∫‖j‖² dt", |r| r.int_sq_jerk, 1.0, "m²/s⁵"),
    ("max joint rate", |r| r.max_joint_speed_rad_s, 1.0, "rad/s"),
    ("iterations", |r| r.iterations.map(|i| i as f64), 1.0, ""),
    ("solve time", |r| r.solve_time_s, 1e3, "ms"),
    ("step time: plans, IK and gates", |r| r.step_time_s, 1e3, "ms"),
];

/// `summary.md`: per backend success and the median / p95 of every metric; pairwise win
/// rates on peak height and smoothness where both backends planned.
pub fn summary(rows: &[Row], backends: &[String], header: &str) -> String {
    let mut s = format!("# exoplan bench\n\n{header}\n\n");
    let scenarios = rows.iter().filter(|r| r.backend == backends[0]).count();
    let _ = writeln!(s, "| metric | {} |", backends.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(backends.len()));
    fn of<'a>(rows: &'a [Row], b: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        rows.iter().filter(move |r| r.backend == b)
    }
    let _ = writeln!(
        s,
        "| planned / scenarios | {} |",
        backends
            .iter()
            .map(|b| format!("{} / {scenarios}", of(rows, b).filter(|r| r.planned()).count()))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        s,
        "| referee violations | {} |",
        backends
            .iter()
            .map(|b| of(rows, b)
                .filter(|r| r.clearance_m.is_some_and(|c| c < -1e-9))
                .count()
                .to_string())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    type Count = (&'static str, fn(&Row) -> bool);
    let counts: [Count; 4] = [
        ("steps the joint controller would refuse (must be 0)", |r| {
            r.controller_refuses == Some(true)
        }),
        ("steps with a leg inside an obstacle (must be 0)", |r| {
            r.leg_clearance_m.is_some_and(|c| c < -1e-9)
        }),
        ("steps with the swing sole below the floor", |r| {
            r.floor_clearance_m.is_some_and(|c| c < -1e-9)
        }),
        ("steps stretched in time", |r| r.stretched == Some(true)),
    ];
    for (name, hit) in counts {
        let cells: Vec<String> = backends
            .iter()
            .map(|b| of(rows, b).filter(|r| hit(r)).count().to_string())
            .collect();
        let _ = writeln!(s, "| {name} | {} |", cells.join(" | "));
    }
    for (name, get, scale, unit) in METRICS {
        let cells: Vec<String> = backends
            .iter()
            .map(|b| {
                let v: Vec<f64> = of(rows, b).filter_map(get).map(|x| x * scale).collect();
                match (quantile(&v, 0.5), quantile(&v, 0.95)) {
                    (Some(m), Some(p)) => format!("{m:.3} / {p:.3}"),
                    _ => "–".into(),
                }
            })
            .collect();
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" ({unit})")
        };
        let _ = writeln!(s, "| {name}{unit}, median / p95 | {} |", cells.join(" | "));
    }
    let _ = writeln!(s, "\nStatuses: {}", statuses(rows, backends));
    let _ = writeln!(
        s,
        "\n## Pairwise, where both planned\n\n| A vs B | both planned | A lower peak | A smoother (∫‖a‖²) |\n|---|---|---|---|"
    );
    for (i, a) in backends.iter().enumerate() {
        for b in &backends[i + 1..] {
            let pairs: Vec<(&Row, &Row)> = of(rows, a)
                .zip(of(rows, b))
                .filter(|(x, y)| x.planned() && y.planned())
                .collect();
            let n = pairs.len();
            let pct = |k: usize| {
                if n == 0 {
                    "–".to_owned()
                } else {
                    format!("{:.1} %", 100.0 * k as f64 / n as f64)
                }
            };
            let lower = pairs.iter().filter(|(x, y)| x.peak_m < y.peak_m).count();
            let smoother = pairs.iter().filter(|(x, y)| x.int_sq_acc < y.int_sq_acc).count();
            let _ = writeln!(s, "| {a} vs {b} | {n} | {} | {} |", pct(lower), pct(smoother));
        }
    }
    s.push_str(&optimality_gap(rows, backends));
    s
}

/// Algorithm 10's optimality gap: how far `random`'s peak lies above `qp-thesis`'s, the
/// exact optimum of the same curve family, per scenario both planned (when both ran).
pub fn optimality_gap(rows: &[Row], backends: &[String]) -> String {
    let has = |b: &str| backends.iter().any(|x| x == b);
    if !(has("random") && has("qp-thesis")) {
        return String::new();
    }
    let peak = |b: &str, scenario: &str| {
        rows.iter()
            .find(|r| r.backend == b && r.scenario == scenario)
            .and_then(|r| r.peak_m)
    };
    let mut gaps: Vec<(f64, &str)> = rows
        .iter()
        // Scenes with an obstacle under the swing: a free step is the same for both.
        .filter(|r| r.backend == "random" && r.clearance_m.is_some())
        .filter_map(|r| {
            Some((
                (r.peak_m? - peak("qp-thesis", &r.scenario)?) * 100.0,
                r.scenario.as_str(),
            ))
        })
        .collect();
    if gaps.is_empty() {
        return "\n## Optimality gap of algorithm 10\n\nNo scenario with an obstacle under the swing planned by both `random` and `qp-thesis`.\n".into();
    }
    gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let at = |q: f64| gaps[((gaps.len() - 1) as f64 * q).round() as usize].0;
    let worst = gaps[gaps.len() - 1];
    format!(
        "\n## Optimality gap of algorithm 10\n\n`random`'s peak above the lowest peak of the same curve family (`qp-thesis`), over the {} scenarios with an obstacle under the swing both planned: median {:.2} cm, p95 {:.2} cm, worst {:.2} cm ({}); {} within 1 mm.\n",
        gaps.len(),
        at(0.5),
        at(0.95),
        worst.0,
        worst.1,
        gaps.iter().filter(|g| g.0 <= 0.1).count()
    )
}

fn statuses(rows: &[Row], backends: &[String]) -> String {
    backends
        .iter()
        .map(|b| {
            let mut counts: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
            for r in rows.iter().filter(|r| &r.backend == b) {
                *counts.entry(r.status.as_str()).or_default() += 1;
            }
            format!(
                "{b}: {}",
                counts
                    .iter()
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

pub(crate) const PALETTE: [RGBColor; 4] = [
    RGBColor(220, 60, 50),
    RGBColor(40, 110, 220),
    RGBColor(30, 160, 80),
    RGBColor(150, 80, 200),
];

/// An empirical CDF per backend of one metric.
pub fn ecdf(
    rows: &[Row],
    backends: &[String],
    get: fn(&Row) -> Option<f64>,
    label: &str,
    title: &str,
    path: &Path,
) -> anyhow::Result<()> {
    let series: Vec<Vec<f64>> = backends
        .iter()
        .map(|b| {
            let mut v: Vec<f64> = rows.iter().filter(|r| &r.backend == b).filter_map(get).collect();
            v.sort_by(f64::total_cmp);
            v
        })
        .collect();
    let hi = series
        .iter()
        .flatten()
        .copied()
        .fold(f64::MIN, f64::max)
        .max(1e-9)
        * 1.05;
    let lo = series.iter().flatten().copied().fold(f64::MAX, f64::min).min(0.0);
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(lo..hi, 0.0..1.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(label)
        .y_desc("fraction of planned steps")
        .draw()
        .map_err(err)?;
    for (k, (b, v)) in backends.iter().zip(&series).enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let n = v.len().max(1) as f64;
        chart
            .draw_series(LineSeries::new(
                v.iter().enumerate().map(|(i, &x)| (x, (i + 1) as f64 / n)),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("{b} ({} planned)", v.len()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], color.stroke_width(2)));
    }
    finish(&mut chart, &root, SeriesLabelPosition::LowerRight, path)
}

/// The sagittal view of the scenario where the backends' peaks differ most.
pub fn most_different(rows: &[Row], backends: &[String], path: &Path) -> anyhow::Result<Option<String>> {
    let mut best: Option<(f64, &str)> = None;
    let scenarios: Vec<&str> = rows
        .iter()
        .filter(|r| r.backend == backends[0])
        .map(|r| r.scenario.as_str())
        .collect();
    for s in scenarios {
        let peaks: Vec<f64> = rows
            .iter()
            .filter(|r| r.scenario == s)
            .filter_map(|r| r.peak_m)
            .collect();
        if peaks.len() >= 2 {
            let spread = peaks.iter().copied().fold(f64::MIN, f64::max)
                - peaks.iter().copied().fold(f64::MAX, f64::min);
            if best.is_none_or(|b| spread > b.0) {
                best = Some((spread, s));
            }
        }
    }
    let Some((_, name)) = best else { return Ok(None) };
    let these: Vec<&Row> = rows
        .iter()
        .filter(|r| r.scenario == name && r.planned())
        .collect();
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (y0, y1) = these
        .iter()
        .flat_map(|r| r.path.iter().map(|p| p.0))
        .fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{name}: swing foot centroid paths, sagittal plane"),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((y0 * 100.0 - 10.0)..(y1 * 100.0 + 10.0), -2.0..45.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("y, forward (cm)")
        .y_desc("z, up (cm)")
        .draw()
        .map_err(err)?;
    let orange = RGBColor(230, 140, 30);
    if let Some(r) = these.first() {
        chart
            .draw_series(r.enlarged.iter().map(|&(a, b, h)| {
                Rectangle::new(
                    [(a * 100.0, 0.0), (b * 100.0, h * 100.0)],
                    orange.mix(0.2).filled(),
                )
            }))
            .map_err(err)?
            .label("enlarged obstacle f2")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], orange.mix(0.3).filled()));
        chart
            .draw_series(r.obstacle.iter().map(|&(a, b, h)| {
                Rectangle::new(
                    [(a * 100.0, 0.0), (b * 100.0, h * 100.0)],
                    RGBColor(110, 110, 110).filled(),
                )
            }))
            .map_err(err)?
            .label("obstacle")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], RGBColor(110, 110, 110).filled()));
    }
    for r in &these {
        let k = backends.iter().position(|b| b == &r.backend).unwrap_or(0);
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                r.path.iter().map(|&(y, z)| (y * 100.0, z * 100.0)),
                color.stroke_width(3),
            ))
            .map_err(err)?
            .label(format!(
                "{} (peak {:.1} cm)",
                r.backend,
                r.peak_m.unwrap_or(0.0) * 100.0
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], color.stroke_width(3)));
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperRight, path)?;
    Ok(Some(name.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gait::StepStatus;

    fn row(scenario: &str, backend: &str, peak: Option<f64>, acc: Option<f64>) -> Row {
        Row {
            peak_m: peak,
            int_sq_acc: acc,
            ..Row::empty(
                scenario,
                backend,
                if peak.is_some() {
                    StepStatus::Optimal
                } else {
                    StepStatus::Infeasible
                },
            )
        }
    }

    /// The gap is random's peak minus qp-thesis's, over obstacle scenes both planned.
    #[test]
    fn the_optimality_gap_is_measured_where_both_cleared_an_obstacle() {
        let over = |mut r: Row| {
            r.clearance_m = Some(0.01);
            r
        };
        let rows = vec![
            over(row("s1", "random", Some(0.30), None)),
            over(row("s1", "qp-thesis", Some(0.25), None)),
            over(row("s2", "random", Some(0.20), None)),
            over(row("s2", "qp-thesis", Some(0.19), None)),
            // A free step (no clearance) and a scene only one planned are not counted.
            row("s3", "random", Some(0.095), None),
            row("s3", "qp-thesis", Some(0.095), None),
            over(row("s4", "random", Some(0.30), None)),
            row("s4", "qp-thesis", None, None),
        ];
        let backends = vec!["random".to_owned(), "qp-thesis".to_owned()];
        let s = optimality_gap(&rows, &backends);
        assert!(s.contains("over the 2 scenarios"), "{s}");
        assert!(s.contains("worst 5.00 cm (s1)"), "{s}");
        assert!(optimality_gap(&rows, &["random".to_owned()]).is_empty());
    }

    #[test]
    fn summary_counts_and_win_rates() {
        let rows = vec![
            row("s1", "a", Some(0.30), Some(10.0)),
            row("s1", "b", Some(0.35), Some(5.0)),
            row("s2", "a", Some(0.20), Some(3.0)),
            row("s2", "b", Some(0.10), Some(4.0)),
            row("s3", "a", None, None),
            row("s3", "b", Some(0.25), Some(1.0)),
        ];
        let backends = vec!["a".to_owned(), "b".to_owned()];
        let s = summary(&rows, &backends, "test");
        assert!(s.contains("| planned / scenarios | 2 / 3 | 3 / 3 |"), "{s}");
        assert!(s.contains("| a vs b | 2 | 50.0 % | 50.0 % |"), "{s}");
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
        let c = csv(&rows);
        assert_eq!(c.lines().count(), 7);
        assert!(c.lines().nth(5).unwrap().starts_with("s3,a,infeasible,"));
    }
}
