//! Encode and decode of the messages that are large or frequent: an 848×480 point cloud
//! (407 040 points, 4.9 MB) and a 200-point joint trajectory.

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lcm_types::Message;
use lcm_types::exo::{JointTrajectoryT, PointCloudT};

fn cloud() -> PointCloudT {
    let points: Vec<[f32; 3]> = (0..848 * 480)
        .map(|i| {
            let (u, v) = ((i % 848) as f32, (i / 848) as f32);
            [(u - 424.0) * 0.002, (v - 240.0) * 0.002, 1.0 + u * 1e-4]
        })
        .collect();
    PointCloudT {
        utime: 1,
        frame_id: "camera_optical".into(),
        n: points.len() as i32,
        points,
    }
}

fn trajectory() -> JointTrajectoryT {
    let n = 200;
    JointTrajectoryT {
        utime: 1,
        num_joints: 6,
        joint_names: [
            "left_hip",
            "left_knee",
            "right_hip",
            "right_knee",
            "left_ankle",
            "right_ankle",
        ]
        .map(String::from)
        .to_vec(),
        n,
        t_s: (0..n).map(|i| f64::from(i) * 0.005).collect(),
        q: (0..n)
            .map(|i| vec![0.1, -0.2, 0.3, f64::from(i) * 1e-3, 0.5, -0.5])
            .collect(),
        qd: (0..n)
            .map(|i| vec![-0.1, 0.2, -0.3, f64::from(i) * 1e-2, 0.0, 1.0])
            .collect(),
    }
}

fn bench<M: Message>(c: &mut Criterion, name: &str, msg: &M) {
    let bytes = msg.encode().unwrap();
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("encode", |b| {
        b.iter(|| std::hint::black_box(msg.encode().unwrap()))
    });
    g.bench_function("decode", |b| {
        b.iter(|| M::decode(std::hint::black_box(&bytes)).unwrap())
    });
    g.finish();
}

fn codec(c: &mut Criterion) {
    bench(c, "point_cloud_848x480", &cloud());
    bench(c, "joint_trajectory_200", &trajectory());
}

criterion_group!(benches, codec);
criterion_main!(benches);
