//! Heap allocations of perception per frame in the steady state (dhat's counting
//! allocator): a [`perception::FrameStream`] analyses the same cloud warm, each analysis
//! handed back (`recycle`) as the node does, and the allocations and bytes of each frame
//! after the first few are printed.
//!
//! `cargo run --release -p perception --example allocations -- FILE.pcd|room:SEED [FRAMES]`

use perception::io::load_cloud;
use perception::{FrameStream, PerceptionSettings};
use planner_api::ExoParams;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

/// Allocations and bytes allocated so far.
fn counts() -> (u64, u64) {
    let s = dhat::HeapStats::get();
    (s.total_blocks, s.total_bytes)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: allocations FILE.pcd|room:SEED [FRAMES]")?;
    let frames: usize = args.next().map_or(Ok(20), |s| s.parse())?;
    let cloud = match path.strip_prefix("room:") {
        Some(seed) => {
            let scene = world::synth::rooms::room(seed.parse()?);
            world::synth::render(&scene.camera, &scene.boxes).cloud
        }
        None => load_cloud(path.as_ref())?,
    };
    let (exo, settings) = (
        planner_api::Checked::<ExoParams>::default(),
        planner_api::Checked::<PerceptionSettings>::default(),
    );
    let _profiler = dhat::Profiler::builder().testing().build();
    let mut stream = FrameStream::new();
    let mut per_frame = Vec::with_capacity(frames);
    for k in 0..frames + 3 {
        let (a0, b0) = counts();
        let analysis = stream.analyze(&cloud, &exo, &settings)?;
        stream.recycle(analysis);
        let (a1, b1) = counts();
        if k >= 3 {
            per_frame.push((a1 - a0, b1 - b0));
        }
    }
    per_frame.sort_unstable();
    let (a, b) = per_frame[per_frame.len() / 2];
    let (most, most_b) = per_frame.iter().copied().max().unwrap_or_default();
    println!(
        "{} points: per frame in the steady state, of {frames} frames: median {a} allocations ({:.2} MB), most {most} ({:.2} MB)",
        cloud.len(),
        b as f64 / 1e6,
        most_b as f64 / 1e6
    );
    Ok(())
}
