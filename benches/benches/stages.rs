//! Each stage and the whole module on the synthetic 848×480 frame, and 3000 forced
//! RANSAC iterations (PCL on the same file: 13.7 ms voxel grid + 3.6 ms plane); the whole
//! module on the 424×240 frame.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use perception::io::load_pcd;
use perception::tracks::{self, TrackGeometry};
use perception::{GroundSettings, PerceptionSettings, RobotFrame, VoxelGrid, analyze, fit_ground, obstacles};
use planner_api::ExoParams;

fn stages(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/synthetic/scene_r848x480_binary.pcd");
    let cloud = load_pcd(&path).expect("the shared synthetic frame");
    let grid = VoxelGrid::new(&cloud, 0.025);
    let centroids = grid.centroids();
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    let mut g = c.benchmark_group("perception/848x480");
    g.bench_function("load_pcd", |b| b.iter(|| load_pcd(std::hint::black_box(&path))));
    g.bench_function("voxel_grid", |b| {
        b.iter(|| VoxelGrid::new(std::hint::black_box(&cloud), 0.025))
    });
    g.bench_function("ground_ransac", |b| {
        b.iter(|| fit_ground(std::hint::black_box(centroids), &GroundSettings::default()))
    });
    let forced = GroundSettings {
        adaptive: false,
        ..GroundSettings::default()
    };
    g.bench_function("ransac_3000_forced", |b| {
        b.iter(|| fit_ground(std::hint::black_box(centroids), &forced))
    });
    let plane = fit_ground(centroids, &settings.ground).expect("the frame has a floor");
    g.bench_function("robot_frame", |b| {
        b.iter(|| {
            let frame =
                RobotFrame::from_plane(std::hint::black_box(&plane), settings.frame).expect("a frame");
            frame.split(
                centroids,
                &plane,
                settings.obstacle_min_height_m,
                settings.max_drop_m,
            )
        })
    });
    let frame = RobotFrame::from_plane(&plane, settings.frame).expect("a frame");
    let split = frame.split(
        centroids,
        &plane,
        settings.obstacle_min_height_m,
        settings.max_drop_m,
    );
    let (floor, obstacle_voxels, drops) = (split.floor, split.obstacle_voxels, split.drops);
    let geometry = TrackGeometry::new(&params);
    let cluster = || {
        obstacles::cluster(
            &grid,
            &cloud,
            &frame,
            std::hint::black_box(&obstacle_voxels),
            settings.obstacle_min_height_m,
            &settings.cluster_limits(&cloud, &params),
            &geometry,
        )
    };
    g.bench_function("obstacles", |b| b.iter(cluster));
    let found = cluster();
    g.bench_function("tracks", |b| {
        b.iter(|| {
            tracks::evaluate(
                &params,
                &geometry,
                &settings.score(),
                std::hint::black_box(&found),
                &floor,
                &drops,
            )
        })
    });
    g.bench_function("whole_module", |b| {
        b.iter(|| analyze(std::hint::black_box(&cloud), &params, &settings))
    });
    g.finish();
    // The D455's 424×240 mode: a quarter of the points.
    let small =
        load_pcd(&path.with_file_name("scene_r424x240_binary.pcd")).expect("the shared 424x240 frame");
    c.bench_function("perception/424x240/whole_module", |b| {
        b.iter(|| analyze(std::hint::black_box(&small), &params, &settings))
    });
}

criterion_group!(benches, stages);
criterion_main!(benches);
