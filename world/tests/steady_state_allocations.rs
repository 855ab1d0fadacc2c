//! A [`perception::FrameStream`] whose analyses are handed back, each fused into the
//! terrain memory first, allocates nothing per frame in the steady state (dhat's counting
//! allocator): on the shared synthetic 848×480 frame, a real office cloud and a synthetic
//! room with obstacles, each analysed warm as the walker moves on.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use perception::io::load_cloud;
use perception::memory::{MemorySettings, Odometry, TerrainMap};
use perception::{FrameStream, PerceptionSettings, PointCloud};
use planner_api::ExoParams;
use world::synth::{render, rooms};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

/// Frames analysed before counting: the first is whole, the buffers grow on the next.
const WARM_FRAMES: usize = 3;

/// Frames counted.
const COUNTED_FRAMES: usize = 5;

fn shared(path: &str) -> PointCloud {
    load_cloud(format!("{}/../../shared/data/{path}", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

#[test]
fn the_steady_state_allocates_nothing() {
    let room = rooms::room(4);
    let clouds = [
        ("shared 848×480", shared("synthetic/scene_r848x480_binary.pcd")),
        (
            "office",
            shared("real/pcl_office_floor_chair/region_growing_rgb_tutorial.pcd"),
        ),
        ("room 4", render(&room.camera, &room.boxes).cloud),
    ];
    let (exo, settings) = (
        planner_api::Checked::<ExoParams>::default(),
        planner_api::Checked::<PerceptionSettings>::default(),
    );
    let _profiler = dhat::Profiler::builder().testing().build();
    for (what, cloud) in &clouds {
        let mut stream = FrameStream::new();
        let mut map = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
        let mut per_frame = [0u64; COUNTED_FRAMES];
        let mut obstacles = 0;
        for k in 0..WARM_FRAMES + COUNTED_FRAMES {
            let before = dhat::HeapStats::get().total_blocks;
            let analysis = stream.analyze(cloud, &exo, &settings).unwrap();
            obstacles = analysis.obstacles.len();
            // 2 cm of walking a frame: the map's window moves over its ring.
            let odometry = Odometry {
                pelvis_y_m: 0.02 * k as f64,
                yaw_rad: 0.0,
                t_s: 0.01 * k as f64,
            };
            map.fuse(&analysis, odometry);
            stream.recycle(analysis);
            let after = dhat::HeapStats::get().total_blocks;
            if let Some(n) = k.checked_sub(WARM_FRAMES) {
                per_frame[n] = after - before;
            }
        }
        assert_eq!(per_frame, [0; COUNTED_FRAMES], "{what}: allocations per frame");
        if *what == "room 4" {
            assert!(obstacles > 0, "the room's frame has obstacles to cluster");
        }
    }
}
