//! Obstacles: the voxels standing above the floor, grouped into Euclidean clusters
//! (cells of the voxel grid within `reach` cells of each other per axis), each measured from its raw points in the
//! robot frame: distance (nearest y), length (y extent), width (x extent), height.

use nalgebra::Vector3;
use planner_api::kinematics::Side;
use rustc_hash::FxHashMap;
use serde::Serialize;

use crate::tracks::TrackGeometry;
use crate::{PointCloud, RobotFrame, VoxelGrid};

/// One obstacle cluster.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Obstacle {
    /// Nearest y of its points (m).
    pub distance_m: f64,
    /// Extent along y (m).
    pub length_m: f64,
    /// Extent along x (m).
    pub width_m: f64,
    /// Height of its top above the floor (m): the 98th percentile of its points' heights,
    /// robust to depth noise and flying pixels.
    pub height_m: f64,
    /// Lowest and highest x (m).
    pub x_range_m: (f64, f64),
    /// Which tracks it touches, left first.
    pub tracks: Vec<Side>,
    /// Its raw points in the robot frame.
    #[serde(skip)]
    pub points_robot: Vec<Vector3<f64>>,
}

/// Groups the obstacle voxels (indices into `grid.voxels`) into clusters and measures them.
pub fn cluster(
    grid: &VoxelGrid,
    cloud: &PointCloud,
    frame: &RobotFrame,
    obstacle_voxels: &[usize],
    min_height_m: f64,
    (min_voxels, min_points, reach): (usize, usize, i64),
    tracks: &TrackGeometry,
) -> Vec<Obstacle> {
    let index: FxHashMap<[i64; 3], usize> = obstacle_voxels
        .iter()
        .enumerate()
        .map(|(k, &v)| (grid.voxels[v].cell, k))
        .collect();
    let mut label = vec![usize::MAX; obstacle_voxels.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for start in 0..obstacle_voxels.len() {
        if label[start] != usize::MAX {
            continue;
        }
        let id = groups.len();
        let mut members = vec![start];
        label[start] = id;
        let mut head = 0;
        while head < members.len() {
            let c = grid.voxels[obstacle_voxels[members[head]]].cell;
            head += 1;
            for dx in -reach..=reach {
                for dy in -reach..=reach {
                    for dz in -reach..=reach {
                        if let Some(&k) = index.get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                            && label[k] == usize::MAX
                        {
                            label[k] = id;
                            members.push(k);
                        }
                    }
                }
            }
        }
        groups.push(members);
    }
    // Raw points of each cluster, in the robot frame.
    let mut raw: Vec<Vec<Vector3<f64>>> = vec![Vec::new(); groups.len()];
    let mut voxel_group = vec![u32::MAX; grid.len()];
    for (k, &v) in obstacle_voxels.iter().enumerate() {
        voxel_group[v] = label[k] as u32;
    }
    for (p, &v) in cloud.points.iter().zip(&grid.point_voxel) {
        let g = voxel_group[v as usize];
        if g != u32::MAX {
            let r = frame.to_robot(&[f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]);
            if r.z > min_height_m {
                raw[g as usize].push(r);
            }
        }
    }
    let mut measured: Vec<Obstacle> = groups
        .iter()
        .zip(raw)
        .filter(|(members, pts)| members.len() >= min_voxels && pts.len() >= min_points.max(1))
        .map(|(_, pts)| measure(pts, tracks))
        .collect();
    merge_contained(&mut measured, tracks);
    measured
}

/// Measures one cluster from its raw points (not empty) in the robot frame.
fn measure(pts: Vec<Vector3<f64>>, tracks: &TrackGeometry) -> Obstacle {
    let fold = |f: fn(&Vector3<f64>) -> f64| {
        pts.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (y0, y1) = fold(|p| p.y);
    let (x0, x1) = fold(|p| p.x);
    let mut z: Vec<f64> = pts.iter().map(|p| p.z).collect();
    z.sort_by(f64::total_cmp);
    let height = z[((z.len() - 1) as f64 * 0.98).round() as usize];
    Obstacle {
        distance_m: y0,
        length_m: y1 - y0,
        width_m: x1 - x0,
        height_m: height,
        x_range_m: (x0, x1),
        tracks: tracks.touched(x0, x1),
        points_robot: pts,
    }
}

/// A cluster whose footprint lies inside another's is part of the same obstacle in the
/// floor's 2.5-D view — typically a side face seen at a grazing angle, whose points fall in
/// lines of constant depth more than the clustering reach below the top face. It joins
/// the larger cluster (largest footprint first), which is measured again and keeps the
/// greater of the two heights.
fn merge_contained(obstacles: &mut Vec<Obstacle>, tracks: &TrackGeometry) {
    let area = |o: &Obstacle| o.length_m * o.width_m;
    let inside = |small: &Obstacle, big: &Obstacle| {
        small.x_range_m.0 >= big.x_range_m.0
            && small.x_range_m.1 <= big.x_range_m.1
            && small.distance_m >= big.distance_m
            && small.distance_m + small.length_m <= big.distance_m + big.length_m
    };
    // Largest first; the survivors keep the clustering's order.
    let mut by_area: Vec<(usize, Obstacle)> = obstacles.drain(..).enumerate().collect();
    by_area.sort_by(|a, b| area(&b.1).total_cmp(&area(&a.1)));
    let mut kept: Vec<(usize, Obstacle)> = Vec::with_capacity(by_area.len());
    for (order, o) in by_area {
        match kept.iter().position(|(_, k)| inside(&o, k)) {
            Some(i) => {
                let mut pts = std::mem::take(&mut kept[i].1.points_robot);
                pts.extend(o.points_robot);
                // Never lower than either part: a small tall part (a post inside a wide low
                // box's footprint) keeps its height, which decides blocking.
                let height_m = kept[i].1.height_m.max(o.height_m);
                kept[i].1 = measure(pts, tracks);
                kept[i].1.height_m = kept[i].1.height_m.max(height_m);
            }
            None => kept.push((order, o)),
        }
    }
    kept.sort_by_key(|(order, _)| *order);
    obstacles.extend(kept.into_iter().map(|(_, o)| o));
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_api::ExoParams;

    fn slab(x: (f64, f64), y: (f64, f64), z: f64, n: usize, tracks: &TrackGeometry) -> Obstacle {
        let pts = (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                Vector3::new(x.0 + s * (x.1 - x.0), y.0 + s * (y.1 - y.0), z)
            })
            .collect();
        measure(pts, tracks)
    }

    #[test]
    fn a_cluster_inside_another_joins_it_and_keeps_the_greater_height() {
        let tracks = TrackGeometry::new(&ExoParams::default());
        // A wide low box, a short post inside its footprint (1 % of the points, so the
        // merged 98th percentile alone would lose it), and a box beside them.
        let low = slab((0.0, 0.4), (0.5, 0.9), 0.05, 990, &tracks);
        let post = slab((0.1, 0.12), (0.6, 0.62), 0.25, 10, &tracks);
        let beside = slab((-0.4, -0.2), (0.5, 0.7), 0.1, 50, &tracks);
        let mut all = vec![post, beside.clone(), low];
        merge_contained(&mut all, &tracks);
        assert_eq!(all.len(), 2);
        // The clustering's order is kept among the survivors: the box beside, then the low
        // box with the post in it.
        assert_eq!(all[0], beside);
        let m = &all[1];
        assert!(
            (m.height_m - 0.25).abs() < 1e-12 && m.points_robot.len() == 1000,
            "height {}",
            m.height_m
        );
        assert!((m.width_m - 0.4).abs() < 1e-12 && (m.length_m - 0.4).abs() < 1e-12);
    }
}
