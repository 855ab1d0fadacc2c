//! A [`perception::FrameStream`] whose analyses are handed back ([`FrameStream::recycle`])
//! refills their buffers: over a stream of unlike frames (rooms with more and fewer
//! obstacles, the shared synthetic and real clouds, cropped and whole, an empty cloud
//! between them) every analysis is exactly the one [`perception::analyze_from`] gives with
//! the stream's prior and buffers of its own.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use perception::io::load_cloud;
use perception::{FootholdAnalysis, FrameStream, PerceptionSettings, PointCloud, analyze_from};
use planner_api::ExoParams;
use world::Scenario;
use world::synth::{render, rooms};

/// Everything but the timings.
fn assert_same(a: &FootholdAnalysis, b: &FootholdAnalysis, what: &str) {
    assert_eq!(
        (a.input_points, a.invalid_points, a.out_of_range_points, a.voxels),
        (b.input_points, b.invalid_points, b.out_of_range_points, b.voxels),
        "{what}: counts"
    );
    assert_eq!(
        (a.cropped, a.cropped_points),
        (b.cropped, b.cropped_points),
        "{what}: crop"
    );
    assert_eq!(a.ground, b.ground, "{what}: floor");
    assert_eq!(a.frame, b.frame, "{what}: robot frame");
    assert_eq!(a.obstacles, b.obstacles, "{what}: obstacles");
    assert_eq!(a.tracks, b.tracks, "{what}: tracks");
    assert_eq!(a.floor_robot, b.floor_robot, "{what}: floor");
    assert_eq!(a.drops_robot, b.drops_robot, "{what}: drops");
}

fn shared(path: &str) -> PointCloud {
    load_cloud(format!("{}/../../shared/data/{path}", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

/// A thesis experiment's scene, flying pixels at half the depth edges.
fn thesis(name: &str) -> PointCloud {
    let path = format!("{}/../scenarios/thesis-{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::load(path.as_ref()).unwrap();
    s.camera.flying_pixel_share = Some(0.5);
    s.render().cloud
}

#[test]
fn a_recycled_stream_analyses_as_a_fresh_one() {
    let room = |seed| {
        let scene = rooms::room(seed);
        render(&scene.camera, &scene.boxes).cloud
    };
    let clouds: Vec<(String, PointCloud)> = [
        ("room 1".to_string(), room(1)),
        ("room 1 again".to_string(), room(1)),
        ("room 4".to_string(), room(4)),
        ("room 4 again".to_string(), room(4)),
        ("an empty cloud".to_string(), PointCloud::default()),
        ("room 2".to_string(), room(2)),
        (
            "shared 848×480".to_string(),
            shared("synthetic/scene_r848x480_binary.pcd"),
        ),
        (
            "shared 848×480 again".to_string(),
            shared("synthetic/scene_r848x480_binary.pcd"),
        ),
        (
            "office".to_string(),
            shared("real/pcl_office_floor_chair/region_growing_rgb_tutorial.pcd"),
        ),
        ("room 6".to_string(), room(6)),
        ("thesis a".to_string(), thesis("a")),
        ("thesis b".to_string(), thesis("b")),
        ("thesis c".to_string(), thesis("c")),
        ("thesis d".to_string(), thesis("d")),
        ("thesis e".to_string(), thesis("e")),
        ("thesis f".to_string(), thesis("f")),
        ("room 6 again".to_string(), room(6)),
    ]
    .into();
    let (exo, settings) = (
        planner_api::Checked::<ExoParams>::default(),
        planner_api::Checked::<PerceptionSettings>::default(),
    );
    let mut recycled = FrameStream::new();
    let (mut cropped, mut obstacle_counts, mut refused) = (0, Vec::new(), 0);
    for (what, cloud) in &clouds {
        let fresh = analyze_from(cloud, &exo, &settings, recycled.prior());
        match (recycled.analyze(cloud, &exo, &settings), fresh) {
            (Ok(a), Ok(b)) => {
                assert_same(&a, &b, what);
                cropped += usize::from(a.cropped);
                obstacle_counts.push(a.obstacles.len());
                recycled.recycle(a);
            }
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string(), "{what}");
                refused += 1;
            }
            (a, b) => panic!("{what}: {:?} vs {:?}", a.err(), b.err()),
        }
    }
    // The stream met frames that crop, and frames with more and fewer obstacles than the
    // last: buffers were refilled both larger and smaller.
    assert!(cropped >= 3, "{cropped} cropped frames");
    assert_eq!(refused, 1, "only the empty cloud is refused");
    assert!(
        obstacle_counts.windows(2).any(|w| w[1] > w[0]) && obstacle_counts.windows(2).any(|w| w[1] < w[0]),
        "obstacle counts {obstacle_counts:?}"
    );
}
