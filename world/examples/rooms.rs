//! Rooms with walls and flying pixels: seeded scenes of boxes in the tracks and walls
//! beside them, rendered with the D455 preset (flying pixels on), analysed with the given
//! density test share; prints box measurement errors, phantom obstacles in the tracks and
//! tracks blocked by a wall.
//!
//! `cargo run --release -p world --example rooms -- [SCENES] [MIN_VOXEL_DENSITY]
//! [FLYING_PIXEL_SHARE]`

use perception::{PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::render;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().map_or(Ok(20), |s| s.parse())?;
    let min_density: f64 = args
        .next()
        .map_or(Ok(perception::DEFAULT_MIN_VOXEL_DENSITY), |s| s.parse())?;
    let flying_share: Option<f64> = args.next().map(|s| s.parse()).transpose()?;

    let settings = planner_api::Checked::new(PerceptionSettings {
        min_voxel_density: min_density,
        ..PerceptionSettings::default()
    })?;
    let params = planner_api::Checked::<ExoParams>::default();
    let mut errs_l = vec![];
    let (mut errs_d, mut errs_h, mut phantoms, mut wall_blocks, mut missed) = (vec![], vec![], 0, 0, 0);
    let (mut times, mut flying) = (vec![], vec![]);
    for seed in 0..n {
        let mut scene = world::synth::rooms::room(seed);
        scene.camera.flying_pixel_share = flying_share.or(scene.camera.flying_pixel_share);
        let r = render(&scene.camera, &scene.boxes);
        let a = analyze(&r.cloud, &params, &settings)?;
        times.push(a.timings.obstacles_s * 1e3);
        flying.push(r.flying_points as f64 / r.cloud.len() as f64);
        for (i, b) in scene
            .boxes
            .iter()
            .enumerate()
            .filter(|(i, _)| !scene.walls.contains(i))
        {
            let t = b.truth();
            let found = a.obstacles.iter().find(|o| {
                o.x_range_m.0 < t.x_range_m.1
                    && o.x_range_m.1 > t.x_range_m.0
                    && (o.distance_m - t.distance_m).abs() < 0.1
            });
            match found {
                Some(o) => {
                    errs_d.push((o.distance_m - t.distance_m).abs());
                    errs_h.push((o.height_m - t.height_m).abs());
                    errs_l.push((o.length_m - t.length_m).abs());
                    if (o.height_m - t.height_m).abs() > 0.01 || (o.distance_m - t.distance_m).abs() > 0.01 {
                        eprintln!(
                            "seed {seed}: box {i} distance {:.3} (true {:.3}) height {:.3} (true {:.3}), {} points",
                            o.distance_m,
                            t.distance_m,
                            o.height_m,
                            t.height_m,
                            o.points_robot.len()
                        );
                    }
                }
                None => {
                    missed += 1;
                    eprintln!("seed {seed}: box {i} not found");
                }
            }
        }
        for o in &a.obstacles {
            let real = scene.boxes.iter().any(|b| {
                let t = b.truth();
                o.x_range_m.0 < t.x_range_m.1 + 0.05
                    && o.x_range_m.1 > t.x_range_m.0 - 0.05
                    && o.distance_m < t.distance_m + t.length_m + 0.05
                    && o.distance_m + o.length_m > t.distance_m - 0.05
            });
            if !real && !o.tracks.is_empty() {
                phantoms += 1;
                eprintln!(
                    "seed {seed}: phantom at y {:.2} x {:?} h {:.3} ({} points)",
                    o.distance_m,
                    o.x_range_m,
                    o.height_m,
                    o.points_robot.len()
                );
            }
        }
        for t in &a.tracks {
            if t.verdict == perception::Verdict::Blocked {
                wall_blocks += 1;
                eprintln!("seed {seed}: {} track blocked", t.side);
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    times.sort_by(f64::total_cmp);
    println!(
        "{n} rooms, density test {min_density}: length error mean {:.2} cm, distance error mean {:.2} cm, height error mean {:.2} cm, missed {missed}, phantoms in tracks {phantoms}, tracks blocked by walls {wall_blocks}, obstacle stage median {:.2} ms, flying pixels {:.2} % of the points",
        100.0 * mean(&errs_l),
        100.0 * mean(&errs_d),
        100.0 * mean(&errs_h),
        times[times.len() / 2],
        100.0 * mean(&flying)
    );
    Ok(())
}
