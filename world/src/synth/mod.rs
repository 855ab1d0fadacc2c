//! A synthetic depth camera: rays cast from a mounted RealSense-like camera over a floor
//! with boxes, with the D455's noise model, and the ground truth of the scene.
//!
//! Robot frame as everywhere (x right, y forward, z up, origin on the floor under the
//! camera); the cloud comes out in the camera's optical frame (x right, y down, z
//! forward), in metres, like a RealSense driver's. Noise: depth σ(z) = k·z² (k = 1e-3 for
//! the D455 preset), 1 mm quantisation, a fraction of pixels dropped, min/max range, and
//! flying pixels: a share of the pixels near a depth discontinuity (a pixel within
//! [`FLYING_PIXEL_BAND_PX`] along its row or column whose true depth differs by more than
//! [`FLYING_PIXEL_JUMP`] of the nearer) take a depth
//! drawn uniformly between the two surfaces, as stereo and time-of-flight cameras mix
//! them at edges. Deterministic for a seed.

use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use perception::io::DepthIntrinsics;
use perception::{Capsule, PointCloud};

mod raycast;
pub mod rooms;

/// Camera presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// RealSense D455 depth at 848×480, 87°×58°.
    #[default]
    D455,
    /// The same at 424×240.
    D455Small,
    /// The same at 1280×720, its largest depth mode.
    D455Hd,
    /// RealSense D415 depth at 1280×720, 65°×40°.
    D415,
}

impl Preset {
    /// The preset's intrinsics.
    pub fn intrinsics(self) -> DepthIntrinsics {
        match self {
            Preset::D455 => DepthIntrinsics::from_fov(848, 480, 87.0, 58.0),
            Preset::D455Small => DepthIntrinsics::from_fov(424, 240, 87.0, 58.0),
            Preset::D455Hd => DepthIntrinsics::from_fov(1280, 720, 87.0, 58.0),
            Preset::D415 => DepthIntrinsics::from_fov(1280, 720, 65.0, 40.0),
        }
    }
}

/// Depth noise model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Noise {
    /// σ = 1e-3·z², 1 mm quantisation, 5 % dropouts.
    #[default]
    D455,
    /// Exact depths.
    None,
}

/// Share of the pixels near a depth discontinuity that fly with the D455 preset.
pub const D455_FLYING_PIXEL_SHARE: f64 = 0.5;

/// Pixels this close (along a row or column) to a depth discontinuity may fly: the
/// stereo matcher's window straddles the edge.
pub const FLYING_PIXEL_BAND_PX: usize = 3;

/// A depth jump between pixels larger than this fraction of the nearer depth is a
/// discontinuity.
pub const FLYING_PIXEL_JUMP: f64 = 0.05;

/// A box standing on the floor, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneBox {
    /// Centre x (m).
    pub center_x_m: f64,
    /// y of the nearest face before yaw (m).
    pub near_y_m: f64,
    /// Size along y (m).
    pub length_m: f64,
    /// Size along x (m).
    pub width_m: f64,
    /// Height (m).
    pub height_m: f64,
    /// Rotation about z (deg).
    #[serde(default)]
    pub yaw_deg: f64,
}

impl SceneBox {
    fn center(&self) -> Vector3<f64> {
        Vector3::new(
            self.center_x_m,
            self.near_y_m + self.length_m / 2.0,
            self.height_m / 2.0,
        )
    }

    fn corners_xy(&self) -> [(f64, f64); 4] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        let ctr = self.center();
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(a, b)| {
            let (lx, ly) = (a * self.width_m / 2.0, b * self.length_m / 2.0);
            (ctr.x + c * lx - s * ly, ctr.y + s * lx + c * ly)
        })
    }

    /// The box's true measures as perception reports them.
    pub fn truth(&self) -> BoxTruth {
        let corners = self.corners_xy();
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (x, y) in corners {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        BoxTruth {
            distance_m: y0,
            length_m: y1 - y0,
            width_m: x1 - x0,
            height_m: self.height_m,
            x_range_m: (x0, x1),
        }
    }

    /// Ray–box intersection (slabs in the box's frame): the entry distance.
    pub fn hit(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        self.placed().hit(origin, dir)
    }

    /// The box as the ray test needs it, worked out once.
    fn placed(&self) -> PlacedBox {
        PlacedBox {
            sin_cos: self.yaw_deg.to_radians().sin_cos(),
            centre: self.center(),
            half: [self.width_m / 2.0, self.length_m / 2.0, self.height_m / 2.0],
        }
    }
}

/// A box's yaw, centre and half sizes, for the ray test of every pixel of a frame.
#[derive(Debug, Clone, Copy)]
struct PlacedBox {
    sin_cos: (f64, f64),
    centre: Vector3<f64>,
    half: [f64; 3],
}

impl PlacedBox {
    /// The radius of the sphere around the box (m).
    fn bounding_radius_m(&self) -> f64 {
        let [a, b, c] = self.half;
        (a * a + b * b + c * c).sqrt() * (1.0 + 1e-9) + 1e-9
    }

    /// Ray–box intersection (slabs in the box's frame): the entry distance.
    fn hit(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let (s, c) = self.sin_cos;
        let rel = origin - self.centre;
        // Into the box frame (rotate by −yaw about z).
        let o = Vector3::new(c * rel.x + s * rel.y, -s * rel.x + c * rel.y, rel.z);
        let d = Vector3::new(c * dir.x + s * dir.y, -s * dir.x + c * dir.y, dir.z);
        let half = self.half;
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-15 {
                if o[k].abs() > half[k] {
                    return None;
                }
            } else {
                let (a, b) = ((-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
                if t0 > t1 {
                    return None;
                }
            }
        }
        Some(t0)
    }
}

/// A hole or a step down cut into the floor, in the robot frame: the floor inside the
/// rectangle is `depth_m` lower, with vertical walls (a long one is a kerb or a stair
/// going down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneHole {
    /// Centre x (m).
    pub center_x_m: f64,
    /// y of its near edge (m).
    pub near_y_m: f64,
    /// Size along y (m).
    pub length_m: f64,
    /// Size along x (m).
    pub width_m: f64,
    /// How far below the floor its bottom is (m).
    pub depth_m: f64,
}

impl SceneHole {
    /// Whether the floor point `(x, y)` is inside the hole's opening.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (x - self.center_x_m).abs() < self.width_m / 2.0
            && y > self.near_y_m
            && y < self.near_y_m + self.length_m
    }

    /// Where a ray that enters the opening at `entry` (its parameter at the floor) meets
    /// the hole: its bottom, or the wall it reaches first.
    fn hit(&self, origin: &Vector3<f64>, dir: &Vector3<f64>, entry: f64) -> f64 {
        let (x0, x1) = (
            self.center_x_m - self.width_m / 2.0,
            self.center_x_m + self.width_m / 2.0,
        );
        let (y0, y1) = (self.near_y_m, self.near_y_m + self.length_m);
        let exit = |o: f64, d: f64, lo: f64, hi: f64| {
            if d > 0.0 {
                (hi - o) / d
            } else if d < 0.0 {
                (lo - o) / d
            } else {
                f64::INFINITY
            }
        };
        let wall = exit(origin.x, dir.x, x0, x1).min(exit(origin.y, dir.y, y0, y1));
        let bottom = (-self.depth_m - origin.z) / dir.z;
        wall.min(bottom).max(entry)
    }
}

/// Ground truth of one box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxTruth {
    /// Nearest y (m).
    pub distance_m: f64,
    /// y extent (m).
    pub length_m: f64,
    /// x extent (m).
    pub width_m: f64,
    /// Height (m).
    pub height_m: f64,
    /// x extent as (min, max) (m).
    pub x_range_m: (f64, f64),
}

/// The camera's mounting and noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Preset.
    pub preset: Preset,
    /// Height of the camera above the floor (m).
    pub height_m: f64,
    /// Pitch downward from the horizontal (deg).
    pub pitch_deg: f64,
    /// Roll about the optical axis (deg).
    pub roll_deg: f64,
    /// Noise model.
    pub noise: Noise,
    /// Seed of the noise.
    pub seed: u64,
    /// Nearest valid depth (m).
    pub min_range_m: f64,
    /// Farthest valid depth (m).
    pub max_range_m: f64,
    /// Share of the pixels near a depth discontinuity that take a depth between the two
    /// surfaces; `None`: the noise preset's ([`D455_FLYING_PIXEL_SHARE`] with `d455`, 0
    /// with `none`).
    pub flying_pixel_share: Option<f64>,
    /// Frames per second (Hz): how often `walk` renders it while the terrain memory is on.
    pub rate_hz: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            preset: Preset::D455,
            height_m: 1.0,
            pitch_deg: 60.0,
            roll_deg: 0.0,
            noise: Noise::D455,
            seed: 1,
            min_range_m: 0.4,
            max_range_m: 6.0,
            flying_pixel_share: None,
            rate_hz: 30.0,
        }
    }
}

impl CameraSpec {
    /// The share of flying pixels at depth discontinuities in effect.
    pub fn flying_pixels(&self) -> f64 {
        self.flying_pixel_share.unwrap_or(match self.noise {
            Noise::D455 => D455_FLYING_PIXEL_SHARE,
            Noise::None => 0.0,
        })
    }

    /// Rotation taking optical-frame vectors to the robot frame.
    pub fn robot_from_optical(&self) -> Rotation3<f64> {
        let p = self.pitch_deg.to_radians();
        let forward = Vector3::new(0.0, p.cos(), -p.sin());
        let right = Vector3::x();
        let down = forward.cross(&right);
        let base = Rotation3::from_basis_unchecked(&[right, down, forward]);
        base * Rotation3::from_axis_angle(&Vector3::z_axis(), self.roll_deg.to_radians())
    }

    /// The floor in the optical frame: `(normal, offset)` with `normal · p + offset = 0`,
    /// the normal pointing to the camera.
    pub fn floor_optical(&self) -> ([f64; 3], f64) {
        let up = self.robot_from_optical().inverse() * Vector3::z();
        ([up.x, up.y, up.z], self.height_m)
    }
}

/// What the synthetic camera produced.
#[derive(Debug, Clone)]
pub struct Render {
    /// Valid points, optical frame.
    pub cloud: PointCloud,
    /// The true floor plane in the optical frame.
    pub floor_optical: ([f64; 3], f64),
    /// Each box's truth, in scene order.
    pub boxes: Vec<BoxTruth>,
    /// Valid points that hit each box.
    pub box_points: Vec<usize>,
    /// Valid points that are flying pixels.
    pub flying_points: usize,
    /// Valid points on the solids (the legs).
    pub solid_points: usize,
}

/// Renders `boxes` on a floor as seen by `camera`.
pub fn render(camera: &CameraSpec, boxes: &[SceneBox]) -> Render {
    render_scene(camera, boxes, &[])
}

/// Renders `boxes` on a floor with `holes` cut into it as seen by `camera`.
pub fn render_scene(camera: &CameraSpec, boxes: &[SceneBox], holes: &[SceneHole]) -> Render {
    render_with(camera, boxes, holes, &[])
}

/// As [`render_scene`], with `solids` (the walker's legs) in the view too.
pub fn render_with(
    camera: &CameraSpec,
    boxes: &[SceneBox],
    holes: &[SceneHole],
    solids: &[Capsule],
) -> Render {
    let k = camera.preset.intrinsics();
    let rot = camera.robot_from_optical();
    let origin = Vector3::new(0.0, 0.0, camera.height_m);
    let mut rng = ChaCha8Rng::seed_from_u64(camera.seed);
    let noisy_preset = camera.noise == Noise::D455;
    let flying = camera.flying_pixels();
    let placed: Vec<PlacedBox> = boxes.iter().map(SceneBox::placed).collect();
    // The frame's buffers, kept from frame to frame on this thread.
    let mut scratch = SCRATCH.with_borrow_mut(std::mem::take);
    // The exact depth image first: what each pixel sees, and at which depth.
    raycast::depth_image(&k, &rot, &origin, (&placed, holes, solids), &mut scratch.image);
    flying_partners(&mut scratch, &k, flying > 0.0);
    // The noise's draws, in pixel order from the one seeded stream: the sequential part.
    let Scratch {
        image,
        partners,
        noisy,
        bands,
        ..
    } = &mut scratch;
    noisy.clear();
    noisy.extend(image.depth.iter().zip(&image.what).zip(partners.iter()).map(
        |((&exact, &what), &other)| {
            let mut depth = exact;
            if depth.is_nan() {
                return (depth, what);
            }
            let mut what = what;
            if !other.is_nan() && rng.random::<f64>() < flying {
                depth += rng.random::<f64>() * (other - depth);
                what = FLEW;
            }
            if noisy_preset {
                if rng.random::<f64>() < 0.05 {
                    return (f64::NAN, what);
                }
                let sigma = 1e-3 * depth * depth;
                if let Ok(n) = Normal::new(0.0, sigma) {
                    depth += n.sample(&mut rng);
                }
            }
            (depth, what)
        },
    ));
    // The points, band by band of rows in parallel, then in pixel order.
    let rows_per_band = 16;
    bands.resize_with(k.height.div_ceil(rows_per_band), Band::default);
    let noisy = &*noisy;
    bands.par_iter_mut().enumerate().for_each(|(b, band)| {
        band.points.clear();
        band.box_points.clear();
        band.box_points.resize(boxes.len(), 0);
        (band.flying_points, band.solid_points) = (0, 0);
        let rows = b * rows_per_band..((b + 1) * rows_per_band).min(k.height);
        for v in rows {
            for u in 0..k.width {
                let (mut depth, what) = noisy[v * k.width + u];
                if depth.is_nan() {
                    continue;
                }
                if noisy_preset {
                    depth = (depth / 1e-3).round() * 1e-3;
                }
                if !(camera.min_range_m..=camera.max_range_m).contains(&depth) {
                    continue;
                }
                match what {
                    raycast::FLOOR => {}
                    FLEW => band.flying_points += 1,
                    i if (i as usize) < boxes.len() => band.box_points[i as usize] += 1,
                    _ => band.solid_points += 1,
                }
                let ray_opt = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
                let p = ray_opt * depth;
                band.points.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
    });
    let mut points = Vec::with_capacity(bands.iter().map(|b| b.points.len()).sum());
    let mut box_points = vec![0usize; boxes.len()];
    let (mut flying_points, mut solid_points) = (0, 0);
    for band in bands.iter() {
        points.extend_from_slice(&band.points);
        for (total, n) in box_points.iter_mut().zip(&band.box_points) {
            *total += n;
        }
        flying_points += band.flying_points;
        solid_points += band.solid_points;
    }
    SCRATCH.set(scratch);
    Render {
        cloud: PointCloud::new(points).with_pixel_pitch(k.pixel_pitch_rad()),
        floor_optical: camera.floor_optical(),
        boxes: boxes.iter().map(SceneBox::truth).collect(),
        box_points,
        flying_points,
        solid_points,
    }
}

/// A frame's working buffers.
#[derive(Debug, Default)]
struct Scratch {
    image: raycast::Depths,
    /// Per pixel, the depth a flying pixel there flies towards (NaN: none).
    partners: Vec<f64>,
    /// Per row and block of [`BLOCK`] pixels along it, the least and greatest depth over
    /// the block's pixels' row bands.
    row_blocks: Vec<(f64, f64)>,
    /// Per block of [`BLOCK`] rows and column, the least and greatest depth over the
    /// block's pixels' column bands.
    column_blocks: Vec<(f64, f64)>,
    /// Per pixel, its depth with the noise drawn (NaN: none, or dropped) and what it
    /// sees ([`FLEW`] for a flying pixel).
    noisy: Vec<(f64, u32)>,
    /// The points of each band of rows, and what they see.
    bands: Vec<Band>,
}

/// A band of rows' points and their counts.
#[derive(Debug, Default)]
struct Band {
    points: Vec<[f32; 3]>,
    box_points: Vec<usize>,
    flying_points: usize,
    solid_points: usize,
}

/// What a flying pixel sees: nothing of the scene's.
const FLEW: u32 = u32::MAX - 1;

thread_local! {
    /// The last frame's buffers on this thread, for the next.
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Pixels per block of the flying pixels' first look.
const BLOCK: usize = 8;

/// The least and greatest of `depths`, NaNs left out (`(∞, −∞)` when none).
fn depth_range(depths: impl Iterator<Item = f64>, range: (f64, f64)) -> (f64, f64) {
    // `f64::min` and `max` pass over NaN.
    depths.fold(range, |(lo, hi), d| (lo.min(d), hi.max(d)))
}

/// Per pixel, the pixel across the largest depth discontinuity within the flying-pixel
/// band, if any and if `flying` (the last of equal ones, in the order: nearer offsets
/// first, right, left, down, up): the depth a flying pixel there would fly towards, into
/// `scratch.partners`. The image is read, never written, so its rows are searched in
/// parallel. A pixel is searched only if some depth of its block's bands lies beyond the
/// jump from its own: a depth qualifies the more, the farther it is from this one, so
/// the extremes of a set of depths holding its bands tell when none does.
fn flying_partners(scratch: &mut Scratch, k: &DepthIntrinsics, flying: bool) {
    let Scratch {
        image,
        partners,
        row_blocks,
        column_blocks,
        ..
    } = scratch;
    let depth = &image.depth;
    partners.clear();
    partners.resize(depth.len(), f64::NAN);
    if !flying {
        return;
    }
    let band = FLYING_PIXEL_BAND_PX;
    let (width, height) = (k.width, k.height);
    let blocks_along = width.div_ceil(BLOCK);
    let empty = (f64::INFINITY, f64::NEG_INFINITY);
    row_blocks.clear();
    row_blocks.resize(height * blocks_along, empty);
    row_blocks
        .par_chunks_mut(blocks_along)
        .enumerate()
        .for_each(|(v, blocks)| {
            let line = &depth[v * width..(v + 1) * width];
            for (j, range) in blocks.iter_mut().enumerate() {
                let from = (j * BLOCK).saturating_sub(band);
                let to = ((j + 1) * BLOCK + band).min(width);
                *range = depth_range(line[from..to].iter().copied(), empty);
            }
        });
    column_blocks.clear();
    column_blocks.resize(height.div_ceil(BLOCK) * width, empty);
    column_blocks
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(i, ranges)| {
            let from = (i * BLOCK).saturating_sub(band);
            let to = ((i + 1) * BLOCK + band).min(height);
            for line in depth[from * width..to * width].chunks_exact(width) {
                for (range, &d) in ranges.iter_mut().zip(line) {
                    *range = (range.0.min(d), range.1.max(d));
                }
            }
        });
    let (w, h) = (width as isize, height as isize);
    partners.par_chunks_mut(width).enumerate().for_each(|(v, row)| {
        for (u, partner) in row.iter_mut().enumerate() {
            let here = depth[v * width + u];
            if here.is_nan() {
                continue;
            }
            let (row_lo, row_hi) = row_blocks[v * blocks_along + u / BLOCK];
            let (column_lo, column_hi) = column_blocks[(v / BLOCK) * width + u];
            let beyond = |d: f64| (d - here).abs() > FLYING_PIXEL_JUMP * d.min(here);
            if !beyond(row_lo.min(column_lo)) && !beyond(row_hi.max(column_hi)) {
                continue;
            }
            let mut largest = f64::NEG_INFINITY;
            for o in 1..=band as isize {
                for (du, dv) in [(o, 0), (-o, 0), (0, o), (0, -o)] {
                    let (x, y) = (u as isize + du, v as isize + dv);
                    if x < 0 || x >= w || y < 0 || y >= h {
                        continue;
                    }
                    let d = depth[y as usize * width + x as usize];
                    if d.is_nan() {
                        continue;
                    }
                    let jump = (d - here).abs();
                    if jump > FLYING_PIXEL_JUMP * d.min(here) && jump >= largest {
                        (largest, *partner) = (jump, d);
                    }
                }
            }
        }
    });
}
