//! `walks.md` and `finished.svg`: a walk study per backend and policy (finished share
//! with its 95 % Wilson interval, collisions, least leg clearance, steps per metre,
//! planning times), the paired comparison of every two backends on the same courses (who
//! finishes where the other does not, with the exact McNemar test), and every walk.

use std::fmt::Write as _;
use std::path::Path;

use gait::Policy;
use plotters::prelude::*;

use super::output::{PALETTE, quantile};
use super::stats::{Paired, Share};
use super::walks::WalkRow;
use crate::courses::IMPASSABLE_SUFFIX;
use crate::plots::err;
use crate::walk::Outcome;

fn walks_of<'a>(rows: &'a [WalkRow], backend: &str, policy: Policy) -> Vec<&'a WalkRow> {
    rows.iter()
        .filter(|r| r.backend == backend && r.footsteps == policy)
        .collect()
}

fn finished(walks: &[&WalkRow]) -> Share {
    Share {
        k: walks.iter().filter(|r| r.outcome == Outcome::Finished).count(),
        n: walks.len(),
    }
}

fn percent(share: Share) -> String {
    match (share.value(), share.wilson_95()) {
        (Some(p), Some((lo, hi))) => format!(
            "{} / {}: {:.0} % ({:.1}–{:.1} %)",
            share.k,
            share.n,
            100.0 * p,
            100.0 * lo,
            100.0 * hi
        ),
        _ => "0 / 0".to_owned(),
    }
}

fn ms(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |s| format!("{:.1}", s * 1e3))
}

/// `walks.md`: the study's `backends` in their order.
pub fn summary(rows: &[WalkRow], backends: &[String], header: &str) -> String {
    let mut out = format!(
        "# exoplan bench: walks\n\n{header}\n\n\
         Finished: walks that finished, with the 95 % Wilson interval of the share. Planning: \
         per step, perception to the gated trajectory; the median of the walks' medians and \
         the longest.\n\n\
         | backend | footsteps | finished (95 % CI) | collisions | least leg clearance (cm) | steps per metre | planning, median (ms) | planning, longest (ms) | wall per walk, median (ms) |\n\
         |---|---|---|---|---|---|---|---|---|\n"
    );
    for b in backends {
        for p in Policy::BOTH {
            let mine = walks_of(rows, b, p);
            if mine.is_empty() {
                continue;
            }
            let least = mine
                .iter()
                .filter_map(|r| r.min_leg_clearance_m)
                .reduce(f64::min)
                .map_or("-".to_owned(), |c| format!("{:.1}", c * 100.0));
            let distance: f64 = mine.iter().map(|r| r.distance_m).sum();
            let steps: usize = mine.iter().map(|r| r.steps).sum();
            let per_metre = if distance > 0.0 {
                format!("{:.2}", steps as f64 / distance)
            } else {
                "-".to_owned()
            };
            let medians: Vec<f64> = mine.iter().filter_map(|r| r.plan_median_s).collect();
            let longest = mine.iter().filter_map(|r| r.plan_max_s).reduce(f64::max);
            let walls: Vec<f64> = mine.iter().map(|r| r.wall_s).collect();
            let _ = writeln!(
                out,
                "| {b} | {p} | {} | {} | {least} | {per_metre} | {} | {} | {} |",
                percent(finished(&mine)),
                mine.iter().map(|r| r.collisions).sum::<usize>(),
                ms(quantile(&medians, 0.5)),
                ms(longest),
                quantile(&walls, 0.5).map_or_else(|| "-".to_owned(), |s| format!("{:.0}", s * 1e3)),
            );
        }
    }
    built_for_section(rows, backends, &mut out);
    paired_section(rows, backends, &mut out);
    out.push_str("\n| course | backend | footsteps | outcome | steps | distance (m) | reason |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.2} | {} |",
            r.course,
            r.backend,
            r.footsteps,
            r.outcome.as_str(),
            r.steps,
            r.distance_m,
            r.reason.as_deref().unwrap_or("")
        );
    }
    out
}

/// Generated courses ([`crate::courses`]): finished of those built finishable, stopped of
/// those built impassable.
fn built_for_section(rows: &[WalkRow], backends: &[String], out: &mut String) {
    let impassable = |r: &WalkRow| r.course.ends_with(IMPASSABLE_SUFFIX);
    if !rows.iter().any(impassable) {
        return;
    }
    out.push_str(
        "\n## As the courses were built\n\nGenerated courses: finished of those built finishable (their \
         certificates), and stopped, without a collision, of those built impassable.\n\n\
         | backend | footsteps | finished of finishable (95 % CI) | stopped of impassable (95 % CI) |\n|---|---|---|---|\n",
    );
    for b in backends {
        for p in Policy::BOTH {
            let mine = walks_of(rows, b, p);
            let (walled, open): (Vec<&WalkRow>, Vec<&WalkRow>) =
                mine.into_iter().partition(|r| impassable(r));
            let stopped = Share {
                k: walled
                    .iter()
                    .filter(|r| r.outcome == Outcome::Stopped && r.collisions == 0)
                    .count(),
                n: walled.len(),
            };
            let _ = writeln!(
                out,
                "| {b} | {p} | {} | {} |",
                percent(finished(&open)),
                percent(stopped)
            );
        }
    }
}

/// The walks of `first` and `second` with `policy`, paired by course: (course, first
/// finished, second finished), for the courses both walked.
pub fn pairs(rows: &[WalkRow], first: &str, second: &str, policy: Policy) -> Vec<(String, bool, bool)> {
    let theirs = walks_of(rows, second, policy);
    walks_of(rows, first, policy)
        .into_iter()
        .filter_map(|a| {
            let b = theirs.iter().find(|b| b.course == a.course)?;
            Some((
                a.course.clone(),
                a.outcome == Outcome::Finished,
                b.outcome == Outcome::Finished,
            ))
        })
        .collect()
}

/// How many discordant courses `walks.md` names one by one.
const NAMED: usize = 12;

fn paired_section(rows: &[WalkRow], backends: &[String], out: &mut String) {
    if backends.len() < 2 {
        return;
    }
    out.push_str(
        "\n## Paired by course\n\nEvery two backends on the same courses: where both finish, where only one does, \
         and the exact McNemar test of the discordant pairs (p < 0.05: one finishes more often; with many pairs, some fall under 0.05 by chance).\n\n\
         | first | second | footsteps | both | first only | second only | neither | McNemar p | only one finishes |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, a) in backends.iter().enumerate() {
        for b in &backends[i + 1..] {
            for p in Policy::BOTH {
                let pairs = pairs(rows, a, b, p);
                if pairs.is_empty() {
                    continue;
                }
                let counts = Paired::count(pairs.iter().map(|&(_, x, y)| (x, y)));
                let discordant: Vec<String> = pairs
                    .iter()
                    .filter(|(_, x, y)| x != y)
                    .map(|(c, x, _)| format!("{c} ({})", if *x { a } else { b }))
                    .collect();
                let named = if discordant.len() > NAMED {
                    format!(
                        "{}, and {} more",
                        discordant[..NAMED].join(", "),
                        discordant.len() - NAMED
                    )
                } else {
                    discordant.join(", ")
                };
                let p_value = match counts.mcnemar_p() {
                    p if p < 0.001 => "< 0.001".to_owned(),
                    p => format!("{p:.3}"),
                };
                let _ = writeln!(
                    out,
                    "| {a} | {b} | {p} | {} | {} | {} | {} | {p_value} | {named} |",
                    counts.both, counts.first_only, counts.second_only, counts.neither,
                );
            }
        }
    }
}

/// `finished.svg`: the finished share of every backend and policy, with its 95 % Wilson
/// interval.
pub fn plot_finished(rows: &[WalkRow], backends: &[String], path: &Path) -> anyhow::Result<()> {
    let groups: Vec<(String, usize, Share)> = backends
        .iter()
        .enumerate()
        .flat_map(|(k, b)| Policy::BOTH.map(|p| (format!("{b} {p}"), k, finished(&walks_of(rows, b, p)))))
        .filter(|g| g.2.n > 0)
        .collect();
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let labels: Vec<String> = groups.iter().map(|g| g.0.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Finished walks per backend and policy (95 % Wilson interval)",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..groups.len() as f64 - 0.5, 0.0..100.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len().max(1))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("finished (%)")
        .draw()
        .map_err(err)?;
    for (i, (_, k, share)) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let x = i as f64;
        if let (Some(p), Some((lo, hi))) = (share.value(), share.wilson_95()) {
            chart
                .draw_series([Rectangle::new(
                    [(x - 0.3, 0.0), (x + 0.3, 100.0 * p)],
                    color.mix(0.5).filled(),
                )])
                .map_err(err)?;
            chart
                .draw_series([
                    PathElement::new([(x, 100.0 * lo), (x, 100.0 * hi)], BLACK.stroke_width(2)),
                    PathElement::new(
                        [(x - 0.1, 100.0 * lo), (x + 0.1, 100.0 * lo)],
                        BLACK.stroke_width(2),
                    ),
                    PathElement::new(
                        [(x - 0.1, 100.0 * hi), (x + 0.1, 100.0 * hi)],
                        BLACK.stroke_width(2),
                    ),
                ])
                .map_err(err)?;
            chart
                .draw_series([Text::new(
                    format!("{} / {}", share.k, share.n),
                    (x - 0.27, 100.0 * p / 2.0),
                    ("sans-serif", 16),
                )])
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
