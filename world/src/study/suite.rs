//! The scenarios of a study: the thesis's six, a seeded random suite, generated courses,
//! or a folder.

use std::path::Path;

use crate::Scenario;
use crate::synth::{CameraSpec, Preset, SceneBox};
use anyhow::Context;
use planner_api::kinematics::Side;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The thesis scenarios, embedded.
pub const THESIS: [(&str, &str); 6] = [
    ("thesis-a", include_str!("../../../scenarios/thesis-a.toml")),
    ("thesis-b", include_str!("../../../scenarios/thesis-b.toml")),
    ("thesis-c", include_str!("../../../scenarios/thesis-c.toml")),
    ("thesis-d", include_str!("../../../scenarios/thesis-d.toml")),
    ("thesis-e", include_str!("../../../scenarios/thesis-e.toml")),
    ("thesis-f", include_str!("../../../scenarios/thesis-f.toml")),
];

/// Parses `--suite`: `thesis`, `random:N`, `random-courses:N` or a folder of scenario TOML
/// files.
/// Generated courses are built for `config`'s exoskeleton and perception.
pub fn load(
    spec: &str,
    seed: u64,
    config: &robot::config::Config,
) -> anyhow::Result<Vec<(String, Scenario)>> {
    if spec == "thesis" {
        return THESIS
            .iter()
            .map(|(n, t)| Ok(((*n).to_owned(), Scenario::from_toml(t, n)?)))
            .collect();
    }
    if let Some(n) = spec.strip_prefix(RANDOM_COURSES) {
        let n: usize = n
            .parse()
            .with_context(|| format!("--suite {RANDOM_COURSES}N needs a count, got `{n}`"))?;
        let options = crate::courses::CourseOptions {
            lowest_m: config.perception.obstacle_min_height_m + crate::courses::SEEN_MARGIN_M,
            ..crate::courses::CourseOptions::default()
        };
        let courses = crate::courses::generate(n, seed, &options, &config.exo).map_err(anyhow::Error::msg)?;
        return Ok(courses.into_iter().map(|c| (c.name, c.scenario)).collect());
    }
    if let Some(n) = spec.strip_prefix("random:") {
        let n: usize = n
            .parse()
            .with_context(|| format!("--suite random:N needs a count, got `{n}`"))?;
        return Ok(random(n, seed));
    }
    let dir = Path::new(spec);
    anyhow::ensure!(
        dir.is_dir(),
        "--suite `{spec}` is neither thesis, random:N nor a folder"
    );
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {spec}"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "no .toml scenarios in {spec}");
    files
        .iter()
        .map(|p| {
            let name = p
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            Ok((name, Scenario::load(p)?))
        })
        .collect()
}

/// The suite of `N` generated courses, finishable by construction under the configured
/// exoskeleton but for the impassable share ([`crate::courses`]): `random-courses:N`.
pub const RANDOM_COURSES: &str = "random-courses:";

/// Whether `spec` is a suite of courses, which `bench` walks instead of planning one step:
/// `random-courses:N`, or a folder whose every scenario has a `[walk]` table.
pub fn is_course_suite(spec: &str) -> bool {
    spec.starts_with(RANDOM_COURSES) || is_course_folder(spec)
}

/// Whether `spec` is a folder of courses: every scenario in it has a `[walk]` table.
pub fn is_course_folder(spec: &str) -> bool {
    let dir = Path::new(spec);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    let tables: Vec<bool> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            std::fs::read_to_string(&p)
                .ok()
                .and_then(|t| t.parse::<toml::Table>().ok())
                .is_some_and(|t| t.contains_key("walk"))
        })
        .collect();
    !tables.is_empty() && tables.iter().all(|&w| w)
}

/// `n` seeded random scenarios: 1–3 boxes 2–20 cm tall (one in ten 20–25 cm: a blocked
/// track), on one track or across both, camera pitch 50–65° and height 0.9–1.1 m, support
/// heel 0–0.3 m, either swing leg; boxes close ahead make short steps necessary.
pub fn random(n: usize, seed: u64) -> Vec<(String, Scenario)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let swing = if rng.random_bool(0.5) {
                Side::Right
            } else {
                Side::Left
            };
            let sign = if swing == Side::Right { 1.0 } else { -1.0 };
            let boxes = (0..rng.random_range(1..=3))
                .map(|_| {
                    let across = rng.random_bool(0.25);
                    let tall = rng.random_bool(0.1);
                    SceneBox {
                        center_x_m: if across {
                            rng.random_range(-0.05..0.05)
                        } else {
                            sign * rng.random_range(0.06..0.14)
                        },
                        near_y_m: rng.random_range(0.08..0.9),
                        length_m: rng.random_range(0.05..0.2),
                        width_m: if across {
                            rng.random_range(0.3..0.45)
                        } else {
                            rng.random_range(0.06..0.15)
                        },
                        height_m: if tall {
                            rng.random_range(0.2..0.25)
                        } else {
                            rng.random_range(0.02..0.2)
                        },
                        yaw_deg: rng.random_range(-10.0..10.0),
                    }
                })
                .collect();
            let scenario = Scenario {
                walk: Default::default(),
                removals: Vec::new(),
                camera: CameraSpec {
                    preset: Preset::D455Small,
                    height_m: rng.random_range(0.9..1.1),
                    pitch_deg: rng.random_range(50.0..65.0),
                    seed: seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
                    ..CameraSpec::default()
                },
                walker: crate::Walker {
                    swing,
                    support_heel_y_m: rng.random_range(0.0..0.3),
                    goal_y_m: None,
                },
                boxes,
                holes: Vec::new(),
            };
            (format!("random-{seed}-{i:04}"), scenario)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suites_load_and_random_is_seeded() {
        assert_eq!(
            load("thesis", 0, &robot::config::Config::default())
                .unwrap()
                .len(),
            6
        );
        let (a, b) = (random(20, 3), random(20, 3));
        assert_eq!(a, b);
        assert_ne!(random(20, 4), a);
        assert!(load("random:x", 0, &robot::config::Config::default()).is_err());
        assert!(
            load("/nonexistent", 0, &robot::config::Config::default())
                .unwrap_err()
                .to_string()
                .contains("neither")
        );
        // The generator's scenarios survive a TOML round trip in the scenario schema.
        for (name, s) in &a {
            let text = toml::to_string(s).unwrap();
            assert_eq!(&Scenario::from_toml(&text, name).unwrap(), s);
        }
    }
}
