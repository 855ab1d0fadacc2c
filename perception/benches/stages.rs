//! Each stage and the whole module on the synthetic 848×480 frame, and 3000 forced
//! RANSAC iterations (PCL on the same file: 13.7 ms voxel grid + 3.6 ms plane).

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use perception::io::load_pcd;
use perception::{GroundSettings, PerceptionSettings, VoxelGrid, analyze, fit_ground};
use planner_api::ExoParams;

fn stages(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/synthetic/scene_r848x480_binary.pcd");
    let cloud = load_pcd(&path).expect("the shared synthetic frame");
    let grid = VoxelGrid::new(&cloud, 0.025);
    let centroids = grid.centroids();
    let params = ExoParams::default();
    let settings = PerceptionSettings::default();
    let mut g = c.benchmark_group("perception/848x480");
    g.bench_function("load_pcd", |b| b.iter(|| load_pcd(std::hint::black_box(&path))));
    g.bench_function("voxel_grid", |b| {
        b.iter(|| VoxelGrid::new(std::hint::black_box(&cloud), 0.025))
    });
    g.bench_function("ground_ransac", |b| {
        b.iter(|| fit_ground(std::hint::black_box(&centroids), &GroundSettings::default()))
    });
    let forced = GroundSettings {
        adaptive: false,
        ..GroundSettings::default()
    };
    g.bench_function("ransac_3000_forced", |b| {
        b.iter(|| fit_ground(std::hint::black_box(&centroids), &forced))
    });
    g.bench_function("whole_module", |b| {
        b.iter(|| analyze(std::hint::black_box(&cloud), &params, &settings))
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
