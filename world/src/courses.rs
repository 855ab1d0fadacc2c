//! Random courses finishable by construction (`exoplan courses generate`, `bench --suite
//! random-courses:N`). Each course is built around a sequence of footholds that the
//! exoskeleton's own rules admit, its certificate: every step within the longest step of
//! the pelvis, forward by more than the least advance, within the legs' reach, and every
//! foot at eq. 2.10's distance from every obstacle of its track. Obstacles (boxes on one
//! track, cables across both) are placed only where the certificate keeps them, with
//! margins, and below the blocking height. A share of the courses is made impassable on
//! purpose, by a wall across both tracks above the blocking height, and labelled so.

use planner_api::ExoParams;
use planner_api::kinematics::Side;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::Scenario;
use crate::scenario::{WalkSpec, Walker};
use crate::synth::{CameraSpec, Preset, SceneBox};

/// What kinds of obstacle the courses hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kinds {
    /// Boxes on one track, from the lowest obstacle to 16 cm tall.
    pub boxes: bool,
    /// Cables across both tracks, up to 2 cm above the lowest obstacle.
    pub cables: bool,
}

/// How the courses are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CourseOptions {
    /// The camera's pitch below the horizontal (deg).
    pub pitch_deg: f64,
    /// The obstacles.
    pub kinds: Kinds,
    /// Share of impassable courses, in [0, 1].
    pub impassable_share: f64,
    /// No obstacle nearer the start than this (m): a run-up in which the first steps are
    /// seen.
    pub run_up_m: f64,
    /// The lowest obstacle (m): perception's `obstacle_min_height_m` and a margin, so that
    /// every obstacle is one perception can see.
    pub lowest_m: f64,
}

/// How far above perception's obstacle threshold the lowest obstacle stands (m).
pub const SEEN_MARGIN_M: f64 = 0.01;

impl Default for CourseOptions {
    fn default() -> Self {
        Self {
            pitch_deg: 60.0,
            kinds: Kinds {
                boxes: true,
                cables: true,
            },
            impassable_share: 0.1,
            run_up_m: 0.0,
            lowest_m: perception::PerceptionSettings::default().obstacle_min_height_m + SEEN_MARGIN_M,
        }
    }
}

impl CourseOptions {
    /// Checks the options, naming what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(20.0..=90.0).contains(&self.pitch_deg) {
            return Err(format!("pitch {} deg is outside [20, 90]", self.pitch_deg));
        }
        if !(0.0..=1.0).contains(&self.impassable_share) {
            return Err(format!(
                "impassable share {} is outside [0, 1]",
                self.impassable_share
            ));
        }
        if !(0.0..=1.5).contains(&self.run_up_m) {
            return Err(format!("run-up {} m is outside [0, 1.5]", self.run_up_m));
        }
        if !(0.0..=0.1).contains(&self.lowest_m) {
            return Err(format!("lowest obstacle {} m is outside [0, 0.1]", self.lowest_m));
        }
        if !self.kinds.boxes && !self.kinds.cables {
            return Err("no obstacle kind: name boxes, cables or both".to_owned());
        }
        Ok(())
    }
}

/// One foothold of a certificate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Foothold {
    /// The foot.
    pub side: Side,
    /// Where its heel lands, world y (m).
    pub heel_y_m: f64,
}

/// Why a course can be finished, or why it cannot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Certificate {
    /// The course.
    pub course: String,
    /// Built to be finished.
    pub finishable: bool,
    /// The footholds, in order, after the two start heels, that finish it (finishable
    /// courses); the steps the walker must not take otherwise.
    pub footholds: Vec<Foothold>,
    /// In words.
    pub why: String,
}

/// A generated course.
#[derive(Debug, Clone, PartialEq)]
pub struct Course {
    /// Its name.
    pub name: String,
    /// The course.
    pub scenario: Scenario,
    /// Why it is finishable, or not.
    pub certificate: Certificate,
}

/// The end of an impassable course's name.
pub const IMPASSABLE_SUFFIX: &str = "-impassable";

/// The generator's own margin on the longest step from the pelvis (m).
const STEP_MARGIN_M: f64 = 0.10;
/// Its margin on eq. 2.10's distance (m).
const DISTANCE_MARGIN_M: f64 = 0.04;
/// The range of a heel's lead over the other heel (m).
const LEAD_M: std::ops::Range<f64> = 0.15..0.35;
/// Tallest box (m): well under the default blocking height of 0.20 m.
const BOX_MAX_M: f64 = 0.16;

/// The course's geometry along y: what a foot or an obstacle covers of a track.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
    sides: [bool; 2],
}

/// The distance a foot's edge keeps from an obstacle `height_m` tall in a course: eq.
/// 2.10's, and at least what keeps the foot's centroid out of the obstacle's enlargement
/// (where no swing starts or ends), plus the margin (m).
fn keep_m(exo: &ExoParams, height_m: f64) -> f64 {
    exo.min_obstacle_distance_m(height_m)
        .max(exo.enlarge_dy_m() - exo.foot_length_m / 2.0)
        + DISTANCE_MARGIN_M
}

/// The generator's margin under the blocking height and the max step height (m).
const HEIGHT_MARGIN_M: f64 = 0.04;

/// The tallest obstacle of a course for `exo` (m): under the blocking height, its
/// enlargement under the max step height, both with the margin, and at most
/// [`BOX_MAX_M`].
fn tallest_m(exo: &ExoParams) -> f64 {
    BOX_MAX_M
        .min(exo.max_obstacle_height_m - HEIGHT_MARGIN_M)
        .min(exo.max_step_height_m - exo.enlarge_dz_m() - HEIGHT_MARGIN_M)
}

/// The generator's margin on the least advance of a step (m).
const ADVANCE_MARGIN_M: f64 = 0.05;

/// The heels in order of landing (the start heels first) and their feet.
fn sequence(start: [f64; 2], swing: Side, footholds: &[Foothold]) -> Vec<Foothold> {
    let mut out = vec![
        Foothold {
            side: swing,
            heel_y_m: start[swing.index()],
        },
        Foothold {
            side: swing.other(),
            heel_y_m: start[swing.other().index()],
        },
    ];
    out.extend_from_slice(footholds);
    out
}

/// Checks a certificate against its course and `exo`'s rules, as the footstep search
/// applies them ([`gait::footsteps::Lookahead::admissible`]), with the generator's margins:
/// the footholds alternate from the walker's swing leg; every step within the longest step
/// of the pelvis, forward by the least advance, within the legs' reach; every foot at eq.
/// 2.10's distance from every box of its track (per cluster, perception's default) and its
/// centroid out of the box's enlargement; every box under the blocking height and its
/// enlargement under the max step height; the last two heels past the finish. `Err` names
/// the first step or foothold that fails.
pub fn check(scenario: &Scenario, footholds: &[Foothold], exo: &ExoParams) -> Result<(), String> {
    let walker = &scenario.walker;
    let all = sequence(walker.start_heels(), walker.swing, footholds);
    let reach = gait::footsteps::double_support_reach_m(exo);
    let half = exo.foot_length_m / 2.0;
    for (i, w) in all.windows(3).enumerate() {
        let (from, support, to) = (w[0], w[1], w[2]);
        if to.side != from.side || support.side == from.side {
            return Err(format!("step {}: the feet do not alternate", i + 1));
        }
        let pelvis = (from.heel_y_m + support.heel_y_m) / 2.0;
        let goal = to.heel_y_m + half;
        if goal - pelvis > exo.max_step_length_m - STEP_MARGIN_M {
            return Err(format!("step {}: {:.3} m from the pelvis", i + 1, goal - pelvis));
        }
        if to.heel_y_m - from.heel_y_m < gait::footsteps::MIN_ADVANCE_M + ADVANCE_MARGIN_M {
            return Err(format!(
                "step {}: advances {:.3} m",
                i + 1,
                to.heel_y_m - from.heel_y_m
            ));
        }
        if (to.heel_y_m - support.heel_y_m) / 2.0 > reach {
            return Err(format!(
                "step {}: the heels {:.3} m apart",
                i + 1,
                to.heel_y_m - support.heel_y_m
            ));
        }
    }
    for b in &scenario.boxes {
        let span = box_span(b, exo);
        if b.height_m >= exo.max_obstacle_height_m {
            return Err(format!(
                "the box at {:.3} m is {:.3} m tall: not under the blocking height",
                b.near_y_m, b.height_m
            ));
        }
        if b.height_m + exo.enlarge_dz_m() > exo.max_step_height_m {
            return Err(format!(
                "the box at {:.3} m is {:.3} m tall: its enlargement is over the max step height",
                b.near_y_m, b.height_m
            ));
        }
        for f in &all {
            if span.sides[f.side.index()] {
                let gap = gap(span, f.heel_y_m, f.heel_y_m + exo.foot_length_m);
                if gap < keep_m(exo, b.height_m) - 1e-9 {
                    return Err(format!(
                        "the {} heel at {:.3} m is {gap:.3} m from the box at {:.3} m",
                        f.side.as_str(),
                        f.heel_y_m,
                        b.near_y_m
                    ));
                }
            }
        }
    }
    let finish = scenario.finish_y_m();
    let last: Vec<f64> = all.iter().rev().take(2).map(|f| f.heel_y_m).collect();
    if last.iter().any(|&h| h < finish) {
        return Err(format!(
            "the last heels {last:?} are not past the finish at {finish:.3} m"
        ));
    }
    Ok(())
}

/// The distance along y between [lo, hi] and a span (0 when they overlap).
fn gap(span: Span, lo: f64, hi: f64) -> f64 {
    (span.lo - hi).max(lo - span.hi).max(0.0)
}

/// What a box covers: its y extent and the tracks its x extent touches (boxes here have no
/// yaw).
fn box_span(b: &SceneBox, exo: &ExoParams) -> Span {
    let tracks = perception::tracks::TrackGeometry::new(exo);
    let (x0, x1) = (b.center_x_m - b.width_m / 2.0, b.center_x_m + b.width_m / 2.0);
    let touched = tracks.touched(x0, x1);
    Span {
        lo: b.near_y_m,
        hi: b.near_y_m + b.length_m,
        sides: Side::BOTH.map(|s| touched.contains(&s)),
    }
}

/// The farthest a start heel stands from the pelvis (m).
const START_HEEL_MAX_M: f64 = 0.3;

/// `count` courses from `seed`, for `exo`; `Err` names the option, or the figure of `exo`,
/// the generator's gait cannot be built with.
pub fn generate(
    count: usize,
    seed: u64,
    options: &CourseOptions,
    exo: &ExoParams,
) -> Result<Vec<Course>, String> {
    options.validate()?;
    let longest = exo.max_step_length_m - STEP_MARGIN_M - exo.foot_length_m / 2.0 - START_HEEL_MAX_M;
    if longest <= LEAD_M.start + 0.01 {
        return Err(format!(
            "the courses' gait needs [exo] max_step_length_m of at least {:.2} m, not {:.2} m",
            exo.max_step_length_m - longest + LEAD_M.start + 0.01,
            exo.max_step_length_m
        ));
    }
    if tallest_m(exo) < options.lowest_m + 0.01 {
        return Err(format!(
            "the courses' obstacles need [exo] max_obstacle_height_m above {:.2} m and max_step_height_m above \
             {:.2} m (the enlargement's {:.2} m included), not {:.2} m and {:.2} m",
            options.lowest_m + 0.01 + HEIGHT_MARGIN_M,
            options.lowest_m + 0.01 + HEIGHT_MARGIN_M + exo.enlarge_dz_m(),
            exo.enlarge_dz_m(),
            exo.max_obstacle_height_m,
            exo.max_step_height_m
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok((0..count)
        .map(|i| {
            let name = format!("course-{seed}-{i:04}");
            let impassable = rng.random_bool(options.impassable_share);
            one(&mut rng, name, seed, i, options, exo, impassable)
        })
        .collect())
}

fn one(
    rng: &mut ChaCha8Rng,
    name: String,
    seed: u64,
    index: usize,
    options: &CourseOptions,
    exo: &ExoParams,
    impassable: bool,
) -> Course {
    let swing = if rng.random_bool(0.5) {
        Side::Right
    } else {
        Side::Left
    };
    let walker = Walker {
        swing,
        support_heel_y_m: rng.random_range(0.1..START_HEEL_MAX_M),
        goal_y_m: None,
    };
    let finish_y_m = rng.random_range(2.0..3.0);
    // The footholds: each heel lands a random lead ahead of the other.
    let start = walker.start_heels();
    let mut heels = start;
    let mut side = swing;
    let mut footholds = Vec::new();
    let half = exo.foot_length_m / 2.0;
    while heels.iter().any(|&h| h < finish_y_m) {
        // The foot's centroid within the longest step of the pelvis, with the margin.
        let other = heels[side.other().index()];
        let pelvis = (heels[0] + heels[1]) / 2.0;
        let longest = exo.max_step_length_m - STEP_MARGIN_M - half - (other - pelvis);
        let heel = other + rng.random_range(LEAD_M.start..LEAD_M.end.min(longest));
        footholds.push(Foothold { side, heel_y_m: heel });
        heels[side.index()] = heel;
        side = side.other();
    }
    let all = sequence(start, swing, &footholds);
    // The obstacles: tried at random, kept where every foot keeps its distance.
    let wanted = rng.random_range(1..=4);
    let mut boxes: Vec<SceneBox> = Vec::new();
    for _ in 0..100 {
        if boxes.len() == wanted {
            break;
        }
        let cable = if options.kinds.boxes && options.kinds.cables {
            rng.random_bool(0.4)
        } else {
            options.kinds.cables
        };
        let (center_x_m, width_m, height_m, lengths) = if cable {
            (
                0.0,
                0.6,
                rng.random_range(options.lowest_m..(options.lowest_m + 0.02).min(tallest_m(exo))),
                0.02..0.05,
            )
        } else {
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let tallest = tallest_m(exo);
            (
                sign * 0.10,
                rng.random_range(0.08..0.14),
                rng.random_range(options.lowest_m..tallest),
                0.04..0.30,
            )
        };
        let probe = SceneBox {
            center_x_m,
            near_y_m: 0.0,
            length_m: 0.0,
            width_m,
            height_m,
            yaw_deg: 0.0,
        };
        // The stretches of the obstacle's tracks between the feet, less eq. 2.10's distance
        // and the margin at both ends, past the run-up, long enough for the obstacle.
        let sides = box_span(&probe, exo).sides;
        let keep = keep_m(exo, height_m);
        let mut feet: Vec<(f64, f64)> = all
            .iter()
            .filter(|f| sides[f.side.index()])
            .map(|f| (f.heel_y_m, f.heel_y_m + exo.foot_length_m))
            .collect();
        feet.sort_by(|a, b| a.0.total_cmp(&b.0));
        let gaps: Vec<(f64, f64)> = feet
            .windows(2)
            .map(|w| ((w[0].1 + keep).max(options.run_up_m), w[1].0 - keep))
            .filter(|(lo, hi)| hi - lo >= lengths.start)
            .collect();
        if gaps.is_empty() {
            continue;
        }
        let (lo, hi) = gaps[rng.random_range(0..gaps.len())];
        let length_m = rng.random_range(lengths.start..lengths.end.min(hi - lo).max(lengths.start + 1e-3));
        if length_m > hi - lo {
            continue;
        }
        let candidate = SceneBox {
            near_y_m: lo + rng.random_range(0.0..=hi - lo - length_m),
            length_m,
            ..probe
        };
        let span = box_span(&candidate, exo);
        let apart = boxes.iter().all(|b| {
            let other = box_span(b, exo);
            gap(span, other.lo, other.hi) >= 0.10
        });
        if apart {
            boxes.push(candidate);
        }
    }
    boxes.sort_by(|a, b| a.near_y_m.total_cmp(&b.near_y_m));
    let mut scenario = Scenario {
        camera: CameraSpec {
            preset: Preset::D455,
            height_m: 1.0,
            pitch_deg: options.pitch_deg,
            seed: seed.wrapping_mul(1_000_003).wrapping_add(index as u64),
            ..CameraSpec::default()
        },
        walker,
        boxes,
        holes: Vec::new(),
        walk: WalkSpec {
            finish_y_m: Some(finish_y_m),
            max_steps: footholds.len() + 8,
            ..WalkSpec::default()
        },
        removals: Vec::new(),
    };
    let certificate = if impassable {
        let height = rng.random_range(exo.max_obstacle_height_m + 0.02..exo.max_obstacle_height_m + 0.10);
        let near = rng.random_range(options.run_up_m.max(0.6)..finish_y_m - 0.3);
        scenario.boxes.push(SceneBox {
            center_x_m: 0.0,
            near_y_m: near,
            length_m: 0.10,
            width_m: 0.6,
            height_m: height,
            yaw_deg: 0.0,
        });
        Certificate {
            course: format!("{name}{IMPASSABLE_SUFFIX}"),
            finishable: false,
            footholds: Vec::new(),
            why: format!(
                "a {:.0} cm wall across both tracks at {near:.2} m: above the {:.0} cm blocking height",
                height * 100.0,
                exo.max_obstacle_height_m * 100.0
            ),
        }
    } else {
        Certificate {
            course: name.clone(),
            finishable: true,
            why: format!(
                "{} footholds, each step admissible and every foot {:.0} cm beyond eq. 2.10's distance from {} obstacles",
                footholds.len(),
                DISTANCE_MARGIN_M * 100.0,
                scenario.boxes.len()
            ),
            footholds,
        }
    };
    Course {
        name: certificate.course.clone(),
        scenario,
        certificate,
    }
}

/// Writes `courses` into `dir`: one `NAME.toml` per course (a comment says what it was
/// built for) and `certificates.json`, every course's certificate.
pub fn write(dir: &std::path::Path, courses: &[Course]) -> anyhow::Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for c in courses {
        let path = dir.join(format!("{}.toml", c.name));
        let built = if c.certificate.finishable {
            "finishable"
        } else {
            "impassable"
        };
        let text = format!(
            "# Generated by `exoplan courses generate`: {built}, {}. Certificate: certificates.json.\n{}",
            c.certificate.why,
            toml::to_string(&c.scenario)?
        );
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    let certificates: Vec<&Certificate> = courses.iter().map(|c| &c.certificate).collect();
    let path = dir.join("certificates.json");
    std::fs::write(&path, serde_json::to_string_pretty(&certificates)?)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_finishable_course_passes_its_certificate_and_the_rest_are_walled() {
        // A lower max step height caps the boxes by their enlargement.
        let low = ExoParams {
            max_step_height_m: 0.22,
            ..ExoParams::default()
        };
        let courses = generate(100, 9, &CourseOptions::default(), &low).unwrap();
        for c in courses.iter().filter(|c| c.certificate.finishable) {
            check(&c.scenario, &c.certificate.footholds, &low).unwrap_or_else(|e| panic!("{}: {e}", c.name));
            assert!(
                c.scenario
                    .boxes
                    .iter()
                    .all(|b| b.height_m + low.enlarge_dz_m() < low.max_step_height_m)
            );
        }
        let exo = ExoParams::default();
        let courses = generate(200, 7, &CourseOptions::default(), &exo).unwrap();
        assert_eq!(
            courses,
            generate(200, 7, &CourseOptions::default(), &exo).unwrap()
        );
        let walled = courses.iter().filter(|c| !c.certificate.finishable).count();
        assert!((8..=35).contains(&walled), "{walled} impassable of 200");
        for c in &courses {
            if c.certificate.finishable {
                check(&c.scenario, &c.certificate.footholds, &exo)
                    .unwrap_or_else(|e| panic!("{}: {e}", c.name));
                assert!(!c.scenario.boxes.is_empty(), "{}", c.name);
                // Every obstacle is one perception sees: above its threshold by the margin.
                let seen = perception::PerceptionSettings::default().obstacle_min_height_m + SEEN_MARGIN_M;
                assert!(c.scenario.boxes.iter().all(|b| b.height_m >= seen), "{}", c.name);
            } else {
                assert!(c.name.ends_with(IMPASSABLE_SUFFIX));
                let wall = c.scenario.boxes.iter().map(|b| b.height_m).fold(0.0, f64::max);
                assert!(wall > exo.max_obstacle_height_m, "{}", c.name);
            }
            // Every course survives the scenario schema.
            let text = toml::to_string(&c.scenario).unwrap();
            assert_eq!(Scenario::from_toml(&text, &c.name).unwrap(), c.scenario);
        }
    }

    #[test]
    fn the_check_refuses_a_foot_too_near_a_box_and_a_step_too_long() {
        let exo = ExoParams::default();
        let c = generate(20, 3, &CourseOptions::default(), &exo)
            .unwrap()
            .into_iter()
            .find(|c| c.certificate.finishable)
            .unwrap();
        let mut footholds = c.certificate.footholds.clone();
        // A box put right under the third foothold.
        let mut near = c.scenario.clone();
        let f = footholds[2];
        near.boxes.push(SceneBox {
            center_x_m: if f.side == Side::Right { 0.10 } else { -0.10 },
            near_y_m: f.heel_y_m + exo.foot_length_m + 0.02,
            length_m: 0.05,
            width_m: 0.10,
            height_m: 0.10,
            yaw_deg: 0.0,
        });
        let err = check(&near, &footholds, &exo).unwrap_err();
        assert!(err.contains("from the box"), "{err}");
        // A step twice as long as the generator makes.
        let last = footholds.len() - 1;
        footholds[last].heel_y_m += 0.8;
        let err = check(&c.scenario, &footholds, &exo).unwrap_err();
        assert!(err.contains(&format!("step {}", last + 1)), "{err}");
        // A step in place.
        let mut short = c.certificate.footholds.clone();
        short[2].heel_y_m = short[0].heel_y_m + 0.02;
        let err = check(&c.scenario, &short, &exo).unwrap_err();
        assert!(err.contains("step 3: advances"), "{err}");
        // A box whose enlargement is over the max step height (far past the feet).
        let low = ExoParams {
            max_step_height_m: 0.25,
            ..ExoParams::default()
        };
        let mut tall = c.scenario.clone();
        tall.boxes.push(SceneBox {
            center_x_m: 0.10,
            near_y_m: 10.0,
            length_m: 0.05,
            width_m: 0.10,
            height_m: 0.17,
            yaw_deg: 0.0,
        });
        let err = check(&tall, &c.certificate.footholds, &low).unwrap_err();
        assert!(err.contains("enlargement is over the max step height"), "{err}");
        // Too few footholds to finish.
        let err = check(&c.scenario, &c.certificate.footholds[..2], &exo).unwrap_err();
        assert!(err.contains("not past the finish"), "{err}");
    }

    #[test]
    fn bad_options_are_named() {
        for (o, says) in [
            (
                CourseOptions {
                    pitch_deg: 5.0,
                    ..CourseOptions::default()
                },
                "pitch",
            ),
            (
                CourseOptions {
                    impassable_share: 1.5,
                    ..CourseOptions::default()
                },
                "impassable share",
            ),
            (
                CourseOptions {
                    kinds: Kinds {
                        boxes: false,
                        cables: false,
                    },
                    ..CourseOptions::default()
                },
                "no obstacle kind",
            ),
        ] {
            assert!(o.validate().unwrap_err().contains(says));
            assert!(
                generate(1, 1, &o, &ExoParams::default())
                    .unwrap_err()
                    .contains(says)
            );
        }
        let short = ExoParams {
            max_step_length_m: 0.5,
            ..ExoParams::default()
        };
        let err = generate(1, 1, &CourseOptions::default(), &short).unwrap_err();
        assert!(err.contains("max_step_length_m of at least"), "{err}");
        let low = ExoParams {
            max_obstacle_height_m: 0.06,
            ..ExoParams::default()
        };
        let err = generate(1, 1, &CourseOptions::default(), &low).unwrap_err();
        assert!(err.contains("max_obstacle_height_m above"), "{err}");
    }
}
