//! The terrain memory's update on an 848×480 frame: fusing the frame's analysis into the
//! map, and the step's view (the frame plus the remembered cells, tracks evaluated again),
//! with the map already holding the frames of half a metre of walking.

use criterion::{Criterion, criterion_group, criterion_main};
use perception::memory::{MemorySettings, Odometry, TerrainMap};
use perception::{PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, SceneBox, render};

fn memory(c: &mut Criterion) {
    let params = planner_api::Checked::<ExoParams>::default();
    let settings = planner_api::Checked::<PerceptionSettings>::default();
    let camera = CameraSpec {
        height_m: 0.95,
        pitch_deg: 40.0,
        ..CameraSpec::default()
    };
    let boxes = |pelvis_y: f64| {
        [(0.1, 0.7, 0.17), (-0.1, 1.2, 0.1), (0.05, 1.8, 0.05)].map(|(x, y, h)| SceneBox {
            center_x_m: x,
            near_y_m: y - pelvis_y,
            length_m: 0.17,
            width_m: 0.17,
            height_m: h,
            yaw_deg: 0.0,
        })
    };
    let frame = |pelvis_y: f64| {
        let r = render(&camera, &boxes(pelvis_y));
        analyze(&r.cloud, &params, &settings).expect("the frame has a floor")
    };
    let mut map = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
    for k in 0..10 {
        let y = 0.05 * f64::from(k);
        map.fuse(
            &frame(y),
            Odometry {
                pelvis_y_m: y,
                yaw_rad: 0.0,
                t_s: f64::from(k) / 30.0,
            },
        );
    }
    let last = frame(0.5);
    let mut t = 10.0 / 30.0;
    let mut g = c.benchmark_group("memory/848x480");
    g.bench_function("fuse", |b| b.iter(|| fuse_next(&mut map, &last, &mut t)));
    g.bench_function("fuse_and_view", |b| {
        b.iter(|| {
            fuse_next(&mut map, &last, &mut t);
            map.analysis(&last, &params, &settings).expect("a view")
        })
    });
    g.finish();
}

/// Fuses `frame` as the next frame at 30 Hz, the pelvis standing at 0.5 m.
fn fuse_next(map: &mut TerrainMap, frame: &perception::FootholdAnalysis, t: &mut f64) {
    *t += 1.0 / 30.0;
    map.fuse(
        std::hint::black_box(frame),
        Odometry {
            pelvis_y_m: 0.5,
            yaw_rad: 0.0,
            t_s: *t,
        },
    );
}

criterion_group!(benches, memory);
criterion_main!(benches);
