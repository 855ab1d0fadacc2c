//! Shared by the accuracy tests: one-to-one matching of detections to true boxes, and
//! error bounds derived from the depth camera's noise model and pixel footprint; and by the
//! floor tests: walls as scene boxes, settings that know the camera's mount.

#![allow(dead_code, clippy::unwrap_used)] // each test binary uses a part

use nalgebra::{Matrix3, Vector3};
use perception::Obstacle;

/// A box's true measures in the robot frame, and the camera it was seen from.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub distance_m: f64,
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
    pub x_range_m: (f64, f64),
}

/// The camera as the bound needs it.
#[derive(Debug, Clone, Copy)]
pub struct Sensor {
    /// Camera height above the floor (m).
    pub height_m: f64,
    /// Focal length (px), the smaller of fx, fy.
    pub focal_px: f64,
    /// Depth noise σ(z) = k·z² (1/m).
    pub noise_k_per_m: f64,
    /// Depth quantum (m).
    pub quantum_m: f64,
    /// What flying pixels may add to an extent that ends at a depth edge (length, width):
    /// the trail points inside the edge voxels that the density test keeps, at most one
    /// voxel leaf (m); 0 without flying pixels.
    pub flying_trail_m: f64,
}

/// What a measure may be off by, from the sensor model alone.
#[derive(Debug, Clone, Copy)]
pub struct Bound {
    /// Distance, length and width (m): an extent is a minimum or maximum over the box's
    /// points, so its noise is the expected extreme of that many normal draws, σ·√(2 ln n),
    /// with σ at the box's far top edge; plus one pixel footprint there on the top face
    /// (the last ray that hits the face may fall that far short of its edge), plus a depth
    /// quantum.
    pub extent_m: f64,
    /// Length and width (m): the extent bound plus the flying pixels' trail.
    pub size_m: f64,
    /// Height (m): the 98th percentile of the top face's points, 2.05σ above the face,
    /// plus a quantum.
    pub height_m: f64,
}

impl Sensor {
    /// The bound for one box seen by `points` valid points: evaluated at its far top
    /// corner, the worst-seen point.
    pub fn bound(&self, t: &Truth, points: usize) -> Bound {
        let x = t.x_range_m.0.abs().max(t.x_range_m.1.abs());
        let far_y = t.distance_m + t.length_m;
        let drop = self.height_m - t.height_m;
        let horizontal = x.hypot(far_y);
        let range = horizontal.hypot(drop);
        let depression = drop.atan2(horizontal);
        let sigma = self.noise_k_per_m * range * range;
        let extreme = (2.0 * (points.max(2) as f64).ln()).sqrt();
        let extent_m = extreme * sigma + range / (self.focal_px * depression.sin()) + self.quantum_m;
        Bound {
            extent_m,
            size_m: extent_m + self.flying_trail_m,
            height_m: 2.05 * sigma + self.quantum_m,
        }
    }
}

fn overlap(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 <= b.1 && b.0 <= a.1
}

/// Matches every true box to its own detection: the one-to-one assignment of least total
/// distance between footprint centres, among pairings whose footprints overlap. Panics
/// (the failure report) when the counts differ or no such assignment exists.
pub fn assign(truth: &[Truth], found: &[Obstacle], what: &str) -> Vec<usize> {
    assert_eq!(
        found.len(),
        truth.len(),
        "{what}: {} obstacles found for {} boxes: {:?}",
        found.len(),
        truth.len(),
        found
            .iter()
            .map(|o| (o.distance_m, o.length_m, o.x_range_m))
            .collect::<Vec<_>>()
    );
    assert!(
        truth.len() <= 7,
        "{what}: the exhaustive assignment is for small scenes"
    );
    let cost = |t: &Truth, o: &Obstacle| -> Option<f64> {
        let ty = (t.distance_m, t.distance_m + t.length_m);
        let oy = (o.distance_m, o.distance_m + o.length_m);
        (overlap(ty, oy) && overlap(t.x_range_m, o.x_range_m)).then(|| {
            let c = |r: (f64, f64)| (r.0 + r.1) / 2.0;
            (c(ty) - c(oy)).hypot(c(t.x_range_m) - c(o.x_range_m))
        })
    };
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut perm: Vec<usize> = (0..found.len()).collect();
    permute(&mut perm, 0, &mut |p| {
        let total: Option<f64> = truth.iter().zip(p).map(|(t, &j)| cost(t, &found[j])).sum();
        if let Some(total) = total
            && best.as_ref().is_none_or(|(b, _)| total < *b)
        {
            best = Some((total, p.to_vec()));
        }
    });
    best.unwrap_or_else(|| panic!("{what}: no one-to-one pairing of boxes and overlapping detections"))
        .1
}

fn permute(p: &mut Vec<usize>, k: usize, visit: &mut dyn FnMut(&[usize])) {
    if k == p.len() {
        visit(p);
        return;
    }
    for i in k..p.len() {
        p.swap(k, i);
        permute(p, k + 1, visit);
        p.swap(k, i);
    }
}

/// Absolute errors per measure, for the printed summary.
#[derive(Default)]
pub struct Errors {
    pub distance: Vec<f64>,
    pub length: Vec<f64>,
    pub width: Vec<f64>,
    pub height: Vec<f64>,
}

impl Errors {
    /// Adds one matched pair and asserts each measure within the bound.
    pub fn check(&mut self, what: &str, t: &Truth, o: &Obstacle, b: Bound) {
        let e = [
            ("distance", (o.distance_m - t.distance_m).abs(), b.extent_m),
            ("length", (o.length_m - t.length_m).abs(), b.size_m),
            ("width", (o.width_m - t.width_m).abs(), b.size_m),
            ("height", (o.height_m - t.height_m).abs(), b.height_m),
        ];
        for (name, err, bound) in e {
            assert!(
                err <= bound,
                "{what}: {name} off by {:.2} cm, bound {:.2} cm (truth {t:?}, found d {:.4} l {:.4} w {:.4} h {:.4})",
                err * 100.0,
                bound * 100.0,
                o.distance_m,
                o.length_m,
                o.width_m,
                o.height_m
            );
        }
        self.distance.push(e[0].1);
        self.length.push(e[1].1);
        self.width.push(e[2].1);
        self.height.push(e[3].1);
    }

    /// Mean and max (cm) per measure, printed.
    pub fn report(&self, what: &str) {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64 * 100.0;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max) * 100.0;
        println!(
            "{what}: {} boxes; mean/max abs error (cm): distance {:.2}/{:.2}, length {:.2}/{:.2}, width {:.2}/{:.2}, height {:.2}/{:.2}",
            self.distance.len(),
            mean(&self.distance),
            max(&self.distance),
            mean(&self.length),
            max(&self.length),
            mean(&self.width),
            max(&self.width),
            mean(&self.height),
            max(&self.height)
        );
    }
}

/// Least-squares plane `(unit normal towards the origin, offset)` through points.
pub fn fit_plane(points: &[[f64; 3]]) -> (Vector3<f64>, f64) {
    let n = points.len() as f64;
    let mean = points.iter().map(|p| Vector3::from(*p)).sum::<Vector3<f64>>() / n;
    let cov = points.iter().fold(Matrix3::zeros(), |acc, p| {
        let d = Vector3::from(*p) - mean;
        acc + d * d.transpose()
    });
    let eig = cov.symmetric_eigen();
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let mut normal: Vector3<f64> = eig.eigenvectors.column(k).into();
    let mut offset = -normal.dot(&mean);
    if offset < 0.0 {
        normal = -normal;
        offset = -offset;
    }
    (normal, offset)
}

/// An upright box as a wall (no yaw).
pub fn wall(
    center_x_m: f64,
    near_y_m: f64,
    length_m: f64,
    width_m: f64,
    height_m: f64,
) -> world::synth::SceneBox {
    world::synth::SceneBox {
        center_x_m,
        near_y_m,
        length_m,
        width_m,
        height_m,
        yaw_deg: 0.0,
    }
}

/// A low, nearly level mount (a wheelchair's or a child-size exoskeleton's): 0.5 m high,
/// 6° down, depths to 10 m.
pub fn low_camera() -> world::synth::CameraSpec {
    world::synth::CameraSpec {
        height_m: 0.5,
        pitch_deg: 6.0,
        max_range_m: 10.0,
        ..world::synth::CameraSpec::default()
    }
}

/// A corridor: walls `half_width_m` either side of the camera (0.1 m thick, 2 m high)
/// from behind it to an end wall `end_m` ahead.
pub fn corridor(half_width_m: f64, end_m: f64) -> Vec<world::synth::SceneBox> {
    vec![
        wall(0.0, end_m, 0.2, 8.0, 3.0),
        wall(-half_width_m, -0.5, end_m + 0.5, 0.1, 2.0),
        wall(half_width_m, -0.5, end_m + 0.5, 0.1, 2.0),
    ]
}

/// Settings that know the mount: the floor normal `camera`'s pitch gives, within the
/// default 25°.
pub fn mounted(camera: &world::synth::CameraSpec) -> planner_api::Checked<perception::PerceptionSettings> {
    planner_api::Checked::new(perception::PerceptionSettings {
        ground: perception::GroundSettings {
            expected_normal: Some(camera.floor_optical().0),
            ..Default::default()
        },
        ..perception::PerceptionSettings::default()
    })
    .unwrap()
}

/// `settings` with every frame analysed whole (no crop around the region).
pub fn whole(
    settings: &planner_api::Checked<perception::PerceptionSettings>,
) -> planner_api::Checked<perception::PerceptionSettings> {
    settings.with(|s| s.crop_margin_m = f64::INFINITY).unwrap()
}

/// The angle (deg) between two floors' normals and the difference of their offsets (m).
pub fn floors_apart(a: &perception::GroundPlane, b: &perception::GroundPlane) -> (f64, f64) {
    let angle = a.normal.dot(&b.normal).clamp(-1.0, 1.0).acos().to_degrees();
    (angle, (a.offset_m - b.offset_m).abs())
}

/// The next frame of `camera` over `boxes`: the same view, the noise of the next seed.
pub fn next_frame(
    camera: &world::synth::CameraSpec,
    boxes: &[world::synth::SceneBox],
) -> perception::PointCloud {
    let camera = world::synth::CameraSpec {
        seed: camera.seed + 1,
        ..*camera
    };
    world::synth::render(&camera, boxes).cloud
}
