//! The camera's exact depth image: every pixel's ray against the floor (with its holes),
//! the boxes and the solids, nearest first. Each object is tested only on the tiles of
//! the image whose rays can reach it — a tile's rays lie within a cone around its mean
//! direction, an object within the cones of its bounding spheres, and the cones must
//! meet — so a pixel's depth is what testing every object gives, for a fraction of the
//! work. Bands of rows are cast in parallel; the depths do not depend on how.

use nalgebra::{Rotation3, Vector3};
use perception::io::DepthIntrinsics;
use perception::{Capsule, Cone, SeenCapsule};
use rayon::prelude::*;

use super::{PlacedBox, SceneHole};

/// Pixels per side of a culling tile.
const TILE: usize = 16;

/// What a pixel's ray hit first, besides a box's index.
pub(super) const FLOOR: u32 = u32::MAX;

/// The exact depth image: per pixel, row-major, the nearest surface's depth along the
/// optical axis (the ray parameter of `origin + s·dir` with `dir`'s optical z = 1; NaN
/// where the ray meets nothing) and what it is ([`FLOOR`], a box by its index, or any
/// solid as the number of boxes).
#[derive(Debug, Default)]
pub(super) struct Depths {
    pub depth: Vec<f64>,
    pub what: Vec<u32>,
}

/// The ray of pixel `(u, v)`, robot frame, its optical z 1.
fn ray(rot: &Rotation3<f64>, k: &DepthIntrinsics, u: usize, v: usize) -> Vector3<f64> {
    let ray_opt = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
    rot * ray_opt
}

/// The cone of every ray of the tile of pixels `u0..u1` × `v0..v1`: around the mean of
/// its corner rays, out to the farthest corner (the rays between lie within).
fn tile_cone(
    rot: &Rotation3<f64>,
    k: &DepthIntrinsics,
    (u0, u1): (usize, usize),
    (v0, v1): (usize, usize),
) -> Cone {
    let corners =
        [(u0, v0), (u1 - 1, v0), (u0, v1 - 1), (u1 - 1, v1 - 1)].map(|(u, v)| ray(rot, k, u, v).normalize());
    let axis = corners.iter().sum::<Vector3<f64>>().normalize();
    let half_rad = corners
        .iter()
        .map(|c| c.dot(&axis).clamp(-1.0, 1.0).acos())
        .fold(0.0, f64::max);
    Cone::around(axis, half_rad)
}

/// The exact depth image into `out`.
pub(super) fn depth_image(
    k: &DepthIntrinsics,
    rot: &Rotation3<f64>,
    origin: &Vector3<f64>,
    (boxes, holes, solids): (&[PlacedBox], &[SceneHole], &[Capsule]),
    out: &mut Depths,
) {
    let box_cones: Vec<Cone> = boxes
        .iter()
        .map(|b| Cone::of_sphere(origin, &b.centre, b.bounding_radius_m()))
        .collect();
    // A solid as the union of its bounding spheres' cones: a leg seen from the pelvis is
    // long and near, and one sphere around it would fill half the view.
    let solid_cones: Vec<Vec<Cone>> = solids
        .iter()
        .map(|c| {
            c.bounding_spheres()
                .map(|(o, r)| Cone::of_sphere(origin, &o, r))
                .collect()
        })
        .collect();
    let seen: Vec<SeenCapsule> = solids.iter().map(|c| c.seen_from(origin)).collect();
    let n = k.width * k.height;
    out.depth.clear();
    out.depth.resize(n, f64::NAN);
    out.what.clear();
    out.what.resize(n, FLOOR);
    out.depth
        .par_chunks_mut(k.width * TILE)
        .zip(out.what.par_chunks_mut(k.width * TILE))
        .enumerate()
        .for_each(|(band, (depths, whats))| {
            let v0 = band * TILE;
            let v1 = (v0 + TILE).min(k.height);
            let (mut near_boxes, mut near_solids) = (Vec::new(), Vec::new());
            // Per solid near the tile, its spheres' cones that meet the tile.
            let mut near_cones: Vec<Cone> = Vec::new();
            for u0 in (0..k.width).step_by(TILE) {
                let u1 = (u0 + TILE).min(k.width);
                let tile = tile_cone(rot, k, (u0, u1), (v0, v1));
                near_boxes.clear();
                near_boxes.extend((0..boxes.len()).filter(|&i| tile.meets(&box_cones[i])));
                near_solids.clear();
                near_cones.clear();
                for (i, cones) in solid_cones.iter().enumerate() {
                    let first = near_cones.len();
                    near_cones.extend(cones.iter().filter(|c| tile.meets(c)));
                    if near_cones.len() > first {
                        near_solids.push((i, first..near_cones.len()));
                    }
                }
                for v in v0..v1 {
                    for u in u0..u1 {
                        let dir = ray(rot, k, u, v);
                        // Depth s along the optical axis: point = origin + s·dir.
                        let floor = (dir.z < 0.0).then(|| {
                            let t = -origin.z / dir.z;
                            let p = origin + dir * t;
                            holes
                                .iter()
                                .find(|h| h.contains(p.x, p.y))
                                .map_or(t, |h| h.hit(origin, &dir, t))
                        });
                        let mut best: Option<(f64, Option<usize>)> = floor.map(|t| (t, None));
                        for &i in &near_boxes {
                            if let Some(s) = boxes[i].hit(origin, &dir)
                                && best.is_none_or(|(t, _)| s < t)
                            {
                                best = Some((s, Some(i)));
                            }
                        }
                        // A ray is tested against a solid only inside one of its spheres'
                        // cones.
                        if !near_solids.is_empty() {
                            let len = dir.norm();
                            let unit = dir / len;
                            for (i, pieces) in &near_solids {
                                if near_cones[pieces.clone()].iter().any(|c| c.contains(&unit))
                                    && let Some(s) = seen[*i].hit_along(&unit, len)
                                    && best.is_none_or(|(t, _)| s < t)
                                {
                                    best = Some((s, Some(boxes.len())));
                                }
                            }
                        }
                        if let Some((d, what)) = best {
                            let at = (v - v0) * k.width + u;
                            depths[at] = d;
                            whats[at] = what.map_or(FLOOR, |i| i as u32);
                        }
                    }
                }
            }
        });
}
