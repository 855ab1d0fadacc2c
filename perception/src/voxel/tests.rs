use super::key::floor_small;
use super::*;
use nalgebra::Isometry3;

impl VoxelGrid {
    /// The grid through the hash path.
    fn with_hash(cloud: &PointCloud, leaf_m: f64) -> Self {
        Self::through(cloud, leaf_m, true, true)
    }

    /// The grid through the hash path or not, and through the dense slots where the
    /// box is small enough or by sorting the runs.
    fn through(cloud: &PointCloud, leaf_m: f64, hashed: bool, dense: bool) -> Self {
        let mut grid = Self::default();
        grid.build(cloud, leaf_m, RangeFilter::ALL, None, hashed, dense);
        grid
    }

    /// Whether the last build went through the dense slots.
    fn went_dense(&self) -> bool {
        !self.scratch.slot_key.is_empty()
    }
}

#[test]
fn centroids_per_cell_and_pcl_order() {
    let cloud = PointCloud::new(vec![
        [0.01, 0.01, 0.01],
        [0.02, 0.0, 0.0],
        [0.03, 0.0, 0.0],
        [-0.01, 0.0, 0.0],
        [0.0, 0.0, 0.03],
    ]);
    let g = VoxelGrid::new(&cloud, 0.025);
    assert_eq!(g.len(), 4);
    let cells: Vec<[i64; 3]> = g.voxels.iter().map(|v| v.cell).collect();
    assert_eq!(cells, vec![[-1, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]]);
    let c = g.voxels[1];
    assert_eq!(c.count, 2);
    assert!((c.centroid[0] - 0.015).abs() < 1e-8 && (c.centroid[1] - 0.005).abs() < 1e-8);
}

#[test]
fn a_huge_extent_does_not_overflow() {
    // 4e7 cells from the origin (PCL's 32-bit index would overflow): beyond the packed
    // keys' ±2²⁰ cells, the hash path takes over.
    let cloud = PointCloud::new(vec![
        [-1e6, -1e6, -1e6],
        [1e6, 1e6, 1e6],
        [1e6, 1e6, 1e6],
        [0.01, 0.0, 0.0],
    ]);
    let g = VoxelGrid::new(&cloud, 0.025);
    assert!(!g.scratch.keys.is_empty(), "the hash path");
    assert_eq!(g.len(), 3);
    assert_eq!(g.voxels[2].count, 2);
    assert_eq!(g.point_voxels(), vec![0, 2, 2, 1]);
}

#[test]
fn a_cloud_far_from_the_origin() {
    // 60 km out (2.4e6 cells): beyond the fast floor's range, a small extent.
    let cloud = PointCloud::new(vec![
        [60_000.0, 1.0, 2.0],
        [60_000.01, 1.0, 2.0],
        [60_000.05, 1.0, 2.0],
    ]);
    let g = VoxelGrid::new(&cloud, 0.025);
    assert!(!g.scratch.keys.is_empty(), "beyond 2²⁰ cells: the hash path");
    assert_eq!(g.voxels.iter().map(|v| v.count).collect::<Vec<_>>(), vec![2, 1]);
    assert_eq!(g.voxels[0].cell, [2_400_000, 40, 80]);
    let mean = (f64::from(60_000.0f32) + f64::from(60_000.01f32)) / 2.0;
    assert_eq!(g.voxels[0].centroid, [mean, f64::from(1.0f32), f64::from(2.0f32)]);
}

#[test]
fn a_small_box_goes_through_the_dense_slots_and_a_huge_one_sorts() {
    let small = PointCloud::new(vec![[0.01, 0.02, 1.0], [0.3, -0.2, 1.5], [0.012, 0.021, 1.001]]);
    let grid = VoxelGrid::new(&small, 0.025);
    assert!(grid.went_dense());
    assert_eq!(
        grid.voxels.iter().map(|v| v.count).collect::<Vec<_>>(),
        vec![2, 1]
    );
    assert!(!VoxelGrid::through(&small, 0.025, false, false).went_dense());
    // 400 m at 2.5 cm on each axis: 2.6·10¹³ cells in the box.
    let huge = PointCloud::new(vec![[-200.0, -200.0, -200.0], [200.0, 200.0, 200.0]]);
    let grid = VoxelGrid::new(&huge, 0.025);
    assert!(!grid.went_dense());
    assert_eq!(grid.len(), 2);
    // A grid that went dense and then sorts does not look dense.
    let mut grid = VoxelGrid::new(&small, 0.025);
    grid.rebuild(&huge, 0.025, RangeFilter::ALL, None);
    assert!(!grid.went_dense());
}

proptest::proptest! {
    /// The run-and-sort path and the hash path, each through the dense slots or by
    /// sorting the runs, give the same cells, centroids, counts, order and
    /// point-to-voxel map: on random walks (scan-order clouds, long runs) and
    /// scattered points, across the origin.
    #[test]
    fn both_paths_agree(
        walk in proptest::collection::vec((-0.03f32..0.03, -0.03f32..0.03, -0.03f32..0.03), 1..2000),
        scatter in proptest::collection::vec((-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0), 0..500),
        leaf_m in 0.005f64..0.2,
    ) {
        let mut p = [0.0f32; 3];
        let mut points: Vec<[f32; 3]> = walk
            .iter()
            .map(|d| {
                p = [p[0] + d.0, p[1] + d.1, p[2] + d.2];
                p
            })
            .collect();
        points.extend(scatter.iter().map(|s| [s.0, s.1, s.2]));
        let cloud = PointCloud::new(points);
        let grid = VoxelGrid::new(&cloud, leaf_m);
        proptest::prop_assert_eq!(&grid, &VoxelGrid::through(&cloud, leaf_m, false, false));
        proptest::prop_assert_eq!(&grid, &VoxelGrid::with_hash(&cloud, leaf_m));
        proptest::prop_assert_eq!(&grid, &VoxelGrid::through(&cloud, leaf_m, true, false));
    }
}

#[test]
fn a_scan_cropped_by_blocks_is_cropped_cell_by_cell() {
    // The shared 848×480 frame in scan order, cropped around boxes seen from a camera
    // 60° down: the key pass leaves out whole blocks of points, the hash path tests
    // every point's cell; both give the same grid, and the same as the full grid's
    // voxels in the cells kept.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/synthetic/scene_r848x480_binary.pcd"
    );
    let cloud = crate::io::load_cloud(path.as_ref()).unwrap();
    let range = RangeFilter::between(0.3, 6.0);
    let full = VoxelGrid::within(&cloud, 0.025, range);
    let mut blocks = 0;
    let runs_in_order = |grid: &VoxelGrid| {
        (0..grid.len()).all(|v| {
            let runs: Vec<Range<usize>> = grid.points_of(v).collect();
            runs.iter().all(|r| r.start < r.end) && runs.windows(2).all(|w| w[0].end < w[1].start)
        })
    };
    for (pitch, half_width_m, ahead_m) in [
        (-1.05, 0.45, 1.5),
        (-0.6, 0.2, 2.0),
        (-0.9, 1.0, 3.0),
        (-1.2, 0.6, 4.0),
    ] {
        let box_from_input = Isometry3::new(
            nalgebra::Vector3::new(0.0, 0.0, 1.0),
            nalgebra::Vector3::new(pitch, 0.0, 0.0),
        );
        let crop = CellCrop::touching(
            &box_from_input,
            [-half_width_m, f64::NEG_INFINITY, f64::NEG_INFINITY],
            [half_width_m, ahead_m, f64::INFINITY],
        );
        let mut packed = VoxelGrid::default();
        packed.rebuild(&cloud, 0.025, range, Some(&crop));
        blocks += packed.scratch.cropped_blocks;
        let mut hashed = VoxelGrid::default();
        hashed.build(&cloud, 0.025, range, Some(&crop), true, true);
        assert!(packed.scratch.keys.is_empty() && !hashed.scratch.keys.is_empty());
        assert_eq!(packed, hashed, "pitch {pitch}");
        assert!(packed.cropped() > 0 && packed.len() > 1000, "pitch {pitch}");
        assert!(runs_in_order(&packed), "pitch {pitch}");
        let mut from = 0;
        for voxel in &packed.voxels {
            from += full.voxels[from..].iter().position(|f| f == voxel).unwrap() + 1;
        }
    }
    assert!(blocks > 1000, "{blocks} blocks left out whole");
    // The 424×240 frame with its invalid pixels as NaN points among the blocks.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/synthetic/scene_r424x240_organized_nan.pcd"
    );
    let cloud = crate::io::load_cloud(path.as_ref()).unwrap();
    let crop = CellCrop::touching(
        &Isometry3::new(
            nalgebra::Vector3::new(0.0, 0.0, 1.0),
            nalgebra::Vector3::new(-1.05, 0.0, 0.0),
        ),
        [-0.45, f64::NEG_INFINITY, f64::NEG_INFINITY],
        [0.45, 1.5, f64::INFINITY],
    );
    let mut packed = VoxelGrid::default();
    packed.rebuild(&cloud, 0.025, range, Some(&crop));
    let mut hashed = VoxelGrid::default();
    hashed.build(&cloud, 0.025, range, Some(&crop), true, true);
    assert_eq!(packed, hashed);
    assert!(
        packed.scratch.cropped_blocks > 100 && packed.excluded() > 1000,
        "{} blocks, {} excluded",
        packed.scratch.cropped_blocks,
        packed.excluded()
    );
    assert!(runs_in_order(&packed));
}

#[test]
fn a_box_far_from_the_input_frame_crops_alike_on_both_paths() {
    // A box side 1000 km along x, a cell's centre near it: in `f32` there the block
    // test's rounding would outgrow its margin, so such a side leaves out no block, and
    // the per-run test keeps or leaves out each cell as the hash path's per-point test
    // does. Near the origin the side leaves out the blocks beyond it.
    let mut points = vec![[0.5333f32, 0.3, 0.3]; 32];
    points.extend((0..64).map(|i| [1.5 + 0.01 * i as f32, 0.3, 0.3]));
    let cloud = PointCloud::new(points);
    let range = RangeFilter::between(0.5, 3.0);
    for (t, hi) in [(1e6, 1e6 + 0.425), (3e5, 3e5 + 0.425), (0.0, 0.425)] {
        let crop = CellCrop::touching(
            &Isometry3::translation(t, 0.0, 0.0),
            [f64::NEG_INFINITY; 3],
            [hi, f64::INFINITY, f64::INFINITY],
        );
        let mut packed = VoxelGrid::default();
        packed.rebuild(&cloud, 0.05, range, Some(&crop));
        let mut hashed = VoxelGrid::default();
        hashed.build(&cloud, 0.05, range, Some(&crop), true, true);
        assert_eq!(packed, hashed, "box side at {hi} m");
        assert!(packed.cropped() >= 64, "{hi}");
        assert_eq!(packed.scratch.cropped_blocks > 0, t == 0.0, "{hi}");
    }
}

#[test]
fn cells_at_the_edge_of_the_packed_keys() {
    // Points on both sides of ±2²⁰ cells on each axis, with a range that takes them
    // all: one cell beyond sends the frame to the hash path, those within pack; both
    // give the hash path's grid.
    let leaf_m = 0.25;
    let edge = NEAR * leaf_m as f32;
    let within = [-edge, (-edge).next_up(), edge.next_down()];
    for (beyond, hashed) in [
        (None, false),
        (Some(edge), true),
        (Some((-edge).next_down()), true),
    ] {
        for axis in 0..3 {
            let mut points = vec![[0.1, 0.2, 0.3]];
            for v in within.iter().chain(&beyond) {
                let mut p = [0.5f32; 3];
                p[axis] = *v;
                points.push(p);
                // A second point in the same cell.
                p[(axis + 1) % 3] += 0.1;
                points.push(p);
            }
            let cloud = PointCloud::new(points);
            let g = VoxelGrid::new(&cloud, leaf_m);
            assert_eq!(!g.scratch.keys.is_empty(), hashed, "{beyond:?} on axis {axis}");
            assert_eq!(g, VoxelGrid::with_hash(&cloud, leaf_m));
            assert_eq!(g.len(), 1 + within.len() - 1 + usize::from(beyond.is_some()));
        }
    }
}

proptest::proptest! {
    /// Points out of range, NaN or infinite are left out exactly as if the cloud had
    /// been filtered first: the same voxels, each holding the same points; a grid
    /// rebuilt over another frame's buffers equals a fresh one.
    #[test]
    fn the_range_filter_is_a_filtered_cloud(
        points in proptest::collection::vec((-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0, 0u8..20), 1..1500),
        min_m in 0.0f64..1.0,
        span_m in 0.5f64..6.0,
    ) {
        let points: Vec<[f32; 3]> = points
            .iter()
            .map(|&(x, y, z, kind)| match kind {
                0 => [f32::NAN, y, z],
                1 => [x, f32::INFINITY, z],
                _ => [x, y, z],
            })
            .collect();
        let range = RangeFilter::between(min_m, min_m + span_m);
        let kept: Vec<usize> = (0..points.len()).filter(|&i| range.takes(&points[i])).collect();
        let filtered = PointCloud::new(kept.iter().map(|&i| points[i]).collect());
        let cloud = PointCloud::new(points);
        let mut grid = VoxelGrid::new(&filtered, 0.05);
        let reference = grid.clone();
        grid.rebuild(&cloud, 0.025, range, None);
        grid.rebuild(&cloud, 0.05, range, None);
        proptest::prop_assert_eq!(&grid.voxels, &reference.voxels);
        proptest::prop_assert_eq!(grid.excluded(), cloud.len() - kept.len());
        let map = grid.point_voxels();
        let mut expected = vec![u32::MAX; cloud.len()];
        for (k, &v) in reference.point_voxels().iter().enumerate() {
            expected[kept[k]] = v;
        }
        proptest::prop_assert_eq!(map, expected);
        proptest::prop_assert_eq!(grid, VoxelGrid::within(&cloud, 0.05, range));
    }
}

proptest::proptest! {
    /// A cropped grid is a subsequence of the full grid, voxel for voxel the same
    /// (cell, centroid, count, points); it holds every voxel with a point in the box;
    /// the hash path crops alike.
    #[test]
    fn a_crop_keeps_whole_voxels_and_every_one_touching_the_box(
        points in proptest::collection::vec((-2.0f32..2.0, -2.0f32..2.0, 0.2f32..4.0), 1..1500),
        (roll, pitch, yaw) in (-0.5f64..0.5, -1.2f64..0.2, -0.5f64..0.5),
        t in (-0.5f64..0.5, -0.5f64..0.5, 0.0f64..1.5),
        half_width_m in 0.1f64..1.5,
        ahead_m in 0.5f64..3.0,
        sorted in proptest::bool::ANY,
    ) {
        let box_from_input = Isometry3::new(
            nalgebra::Vector3::new(t.0, t.1, t.2),
            nalgebra::Vector3::new(roll, pitch, yaw),
        );
        let (lo, hi) = ([-half_width_m, f64::NEG_INFINITY, -0.3], [half_width_m, ahead_m, f64::INFINITY]);
        let crop = CellCrop::touching(&box_from_input, lo, hi);
        // Every fifth point moved onto one of the range's spheres, where the key pass's
        // `f32` range test is uncertain and the exact one decides; or, in order along x
        // as a scan's neighbours lie together, every point well in range, so that whole
        // blocks beside the box are left out.
        let range = if sorted { RangeFilter::between(0.1, 10.0) } else { RangeFilter::between(0.5, 3.0) };
        let mut points: Vec<[f32; 3]> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let p = [p.0, p.1, p.2];
                let r = p.iter().map(|v| v * v).sum::<f32>().sqrt();
                match i % 10 {
                    0 if !sorted => p.map(|v| v * (0.5 / r)),
                    5 if !sorted => p.map(|v| v * (3.0 / r)),
                    _ => p,
                }
            })
            .collect();
        if sorted {
            points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        }
        let cloud = PointCloud::new(points);
        let full = VoxelGrid::within(&cloud, 0.05, range);
        let mut cropped = VoxelGrid::default();
        cropped.rebuild(&cloud, 0.05, range, Some(&crop));
        let mut from = 0;
        for (v, voxel) in cropped.voxels.iter().enumerate() {
            let at = from + full.voxels[from..].iter().position(|f| f.cell == voxel.cell).unwrap();
            proptest::prop_assert_eq!(voxel, &full.voxels[at]);
            proptest::prop_assert_eq!(cropped.points_of(v).collect::<Vec<_>>(), full.points_of(at).collect::<Vec<_>>());
            from = at + 1;
        }
        let inside = |p: &[f32; 3]| {
            let b = box_from_input * nalgebra::Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            (0..3).all(|k| lo[k] <= b[k] && b[k] <= hi[k])
        };
        for (v, voxel) in full.voxels.iter().enumerate() {
            if full.points_of(v).flatten().any(|i| inside(&cloud.points[i])) {
                proptest::prop_assert!(cropped.voxels.iter().any(|c| c.cell == voxel.cell), "{:?} touches the box", voxel.cell);
            }
        }
        let kept: usize = cropped.voxels.iter().map(|v| v.count as usize).sum();
        proptest::prop_assert_eq!(cropped.excluded(), full.excluded());
        proptest::prop_assert_eq!(cropped.cropped(), cloud.len() - full.excluded() - kept);
        let mut hashed = VoxelGrid::default();
        hashed.build(&cloud, 0.05, range, Some(&crop), true, true);
        proptest::prop_assert_eq!(hashed, cropped);
    }
}

#[test]
fn infinite_points_are_left_out() {
    // Nine finite points and three more (the key pass's lanes take four at a time).
    let finite: Vec<[f32; 3]> = (0..9).map(|i| [0.01 * i as f32, 0.0, 0.5]).collect();
    let mut points = vec![[f32::NEG_INFINITY, 0.0, 0.0], [0.0, f32::INFINITY, 0.0]];
    points.extend(&finite);
    points.push([f32::NAN, 0.0, 0.0]);
    let mut reference = PointCloud::new(vec![[f32::NAN; 3]; 2]);
    reference.points.extend(&finite);
    reference.points.push([f32::NAN; 3]);
    for range in [
        RangeFilter::ALL,
        RangeFilter::between(0.0, f64::INFINITY),
        RangeFilter::between(0.0, 20.0),
    ] {
        let g = VoxelGrid::within(&PointCloud::new(points.clone()), 0.025, range);
        assert_eq!(g, VoxelGrid::within(&reference, 0.025, range), "{range:?}");
        assert_eq!(g.excluded(), 3);
        assert!(g.centroids().iter().flatten().all(|v| v.is_finite()));
        // No point taken lies far: the fast path, not the hash map.
        assert!(g.scratch.keys.is_empty(), "{range:?}");
    }
}

#[test]
fn no_point_in_range_is_an_empty_grid() {
    let cloud = PointCloud::new(vec![[0.01, 0.0, 0.0], [30.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]]);
    let g = VoxelGrid::within(&cloud, 0.025, RangeFilter::between(0.1, 20.0));
    assert!(g.is_empty());
    assert_eq!(g.excluded(), 3);
    assert_eq!(g.points_of(0).count(), 0);
}

#[test]
fn small_floor_is_floor() {
    // Integers, half-integers and their float neighbours at every magnitude up to 2²².
    let mut m = 1e-3f32;
    while m < 4_194_304.0 {
        for base in [m, m.round(), m.round() + 0.5, m.floor() - 0.5] {
            for w in [base, base.next_down(), base.next_up()] {
                for w in [w, -w] {
                    if w.abs() < 4_194_304.0 {
                        assert_eq!(floor_small(w), w.floor() as i32, "{w}");
                    }
                }
            }
        }
        m *= 1.07;
    }
    for w in [
        0.0f32,
        -0.0,
        1e-30,
        -1e-30,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        -2.5,
        0.999_999_94,
    ] {
        assert_eq!(floor_small(w), w.floor() as i32, "{w}");
    }
}

#[test]
fn fast_floor_is_floor() {
    for v in [
        -2.5f32,
        -2.0,
        -1.0e-7,
        0.0,
        1.0e-7,
        0.999_999,
        1.0,
        39.999_996,
        -39.999_996,
        f32::NEG_INFINITY,
        f32::INFINITY,
        -1e30,
        1e30,
    ] {
        assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
    }
}
