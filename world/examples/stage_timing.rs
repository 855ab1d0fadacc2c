//! Median time of each perception stage over repeated runs on one cloud.
//!
//! `cargo run --release -p perception --example stage_timing -- FILE.pcd|room:SEED [RUNS]`
//! (`room:SEED`: the seeded room of `world::synth::rooms`, rendered).

use std::time::Instant;

use perception::io::load_cloud;
use perception::{PerceptionSettings, VoxelGrid, analyze};
use planner_api::ExoParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: stage_timing FILE.pcd [RUNS]")?;
    let runs: usize = args.next().map_or(Ok(30), |s| s.parse())?;
    let t = Instant::now();
    let cloud = match path.strip_prefix("room:") {
        Some(seed) => {
            let scene = world::synth::rooms::room(seed.parse()?);
            world::synth::render(&scene.camera, &scene.boxes).cloud
        }
        None => load_cloud(path.as_ref())?,
    };
    println!(
        "load: {:.2} ms, {} points",
        t.elapsed().as_secs_f64() * 1e3,
        cloud.len()
    );
    let (mut voxel, mut total, mut obstacles) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let g = VoxelGrid::new(&cloud, 0.025);
        voxel.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(g);
        let a = analyze(
            &cloud,
            &planner_api::Checked::<ExoParams>::default(),
            &planner_api::Checked::<PerceptionSettings>::default(),
        )?;
        total.push(a.timings.total_s * 1e3);
        obstacles.push(a.timings.obstacles_s * 1e3);
        last = Some(a);
    }
    voxel.sort_by(f64::total_cmp);
    total.sort_by(f64::total_cmp);
    obstacles.sort_by(f64::total_cmp);
    if let Some(a) = last {
        let t = a.timings;
        println!(
            "median voxel grid alone {:.2} ms; obstacle stage {:.2} ms; whole module {:.2} ms (last run: voxel {:.2}, ground {:.2}, frame {:.2}, obstacles {:.2}, tracks {:.2} ms)",
            voxel[runs / 2],
            obstacles[runs / 2],
            total[runs / 2],
            t.voxel_s * 1e3,
            t.ground_s * 1e3,
            t.frame_s * 1e3,
            t.obstacles_s * 1e3,
            t.tracks_s * 1e3
        );
    }
    Ok(())
}
