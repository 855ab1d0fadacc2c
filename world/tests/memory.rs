#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

//! The terrain memory on frames of the synthetic camera: what left the view is kept where
//! it stands, floor seen clears, nothing unseen is invented, and the map stays bounded.

use nalgebra::Vector3;
use perception::memory::{MemorySettings, Odometry, Terrain, TerrainMap};
use perception::{FootholdAnalysis, PerceptionSettings, analyze};
use planner_api::ExoParams;
use world::synth::{CameraSpec, Preset, SceneBox, render};

/// A pelvis camera pitched 40° at 0.95 m: nothing within ~0.37 m of the pelvis is in view.
fn camera() -> CameraSpec {
    CameraSpec {
        preset: Preset::D455Small,
        height_m: 0.95,
        pitch_deg: 40.0,
        ..CameraSpec::default()
    }
}

/// A 10 cm box on the right track, world y 0.6..0.77.
fn world_box() -> SceneBox {
    SceneBox {
        center_x_m: 0.1,
        near_y_m: 0.6,
        length_m: 0.17,
        width_m: 0.17,
        height_m: 0.1,
        yaw_deg: 0.0,
    }
}

/// The frame seen with the pelvis at world `y`, of `boxes` given in the world frame.
fn frame(y: f64, boxes: &[SceneBox]) -> FootholdAnalysis {
    let shifted: Vec<SceneBox> = boxes
        .iter()
        .map(|b| SceneBox {
            near_y_m: b.near_y_m - y,
            ..*b
        })
        .collect();
    let r = render(&camera(), &shifted);
    analyze(
        &r.cloud,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap()
}

fn fused(map: &mut TerrainMap, y: f64, t: f64, boxes: &[SceneBox]) -> FootholdAnalysis {
    let a = frame(y, boxes);
    map.fuse(
        &a,
        Odometry {
            pelvis_y_m: y,
            yaw_rad: 0.0,
            t_s: t,
        },
    );
    map.analysis(
        &a,
        &planner_api::Checked::<ExoParams>::default(),
        &planner_api::Checked::<PerceptionSettings>::default(),
    )
    .unwrap()
}

/// The obstacle on the right track nearest the box's world place, in world y.
fn box_near(a: &FootholdAnalysis, pelvis_y: f64) -> Option<(f64, f64)> {
    a.obstacles
        .iter()
        .filter(|o| o.x_range_m.1 > 0.05 && o.x_range_m.0 < 0.15)
        .map(|o| (o.distance_m + pelvis_y, o.height_m))
        .find(|(y, _)| (y - 0.6).abs() < 0.1)
}

#[test]
fn a_box_out_of_view_is_remembered_where_it_stands() {
    let mut map = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
    let b = [world_box()];
    let first = fused(&mut map, 0.0, 0.0, &b);
    assert!(
        box_near(&first, 0.0).is_some(),
        "the box in view: {:?}",
        first.obstacles
    );
    // Half a metre on, the box is below the view.
    let now = frame(0.5, &b);
    assert!(box_near(&now, 0.5).is_none(), "the box should be out of view");
    let later = fused(&mut map, 0.5, 1.0, &b);
    let (y, h) = box_near(&later, 0.5).unwrap_or_else(|| panic!("forgotten: {:?}", later.obstacles));
    assert!((y - 0.6).abs() <= 0.026, "remembered at y {y:.3}");
    assert!((h - 0.1).abs() <= 0.01, "remembered {h:.3} tall");
    // The right track sees it again: not free.
    assert_ne!(
        later.track(planner_api::kinematics::Side::Right).verdict,
        perception::Verdict::Free
    );
    // Without memory the frame alone has nothing on the right track there.
    assert!(
        now.track(planner_api::kinematics::Side::Right)
            .max_height_m
            .is_none_or(|h| h < 0.05)
    );
}

#[test]
fn floor_seen_where_a_box_was_clears_it_and_nothing_unseen_is_invented() {
    let mut map = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
    fused(&mut map, 0.0, 0.0, &[world_box()]);
    // The box is taken away while the floor there is still in view: cleared.
    let cleared = fused(&mut map, 0.0, 0.5, &[]);
    assert!(box_near(&cleared, 0.0).is_none(), "{:?}", cleared.obstacles);
    // Out of view afterwards, it stays cleared.
    let on = fused(&mut map, 0.5, 1.0, &[]);
    assert!(box_near(&on, 0.5).is_none(), "{:?}", on.obstacles);
    // A box that appears only once it is out of view was never seen: not invented.
    let mut fresh = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
    fused(&mut fresh, 0.0, 0.0, &[]);
    let unseen = fused(&mut fresh, 0.5, 1.0, &[world_box()]);
    assert!(box_near(&unseen, 0.5).is_none(), "{:?}", unseen.obstacles);
}

#[test]
fn memory_ages_out_and_stays_bounded() {
    let settings = planner_api::Checked::new(MemorySettings {
        max_age_s: 2.0,
        ..MemorySettings::default()
    })
    .unwrap();
    let mut map = TerrainMap::new(&settings);
    fused(&mut map, 0.0, 0.0, &[world_box()]);
    assert!(box_near(&fused(&mut map, 0.5, 1.5, &[world_box()]), 0.5).is_some());
    // Older than max_age_s: gone.
    assert!(box_near(&fused(&mut map, 0.5, 2.5, &[world_box()]), 0.5).is_none());
    // A long walk: the ring holds what it held at the start, no more; only cells near
    // the walker are remembered.
    let capacity = map.capacity();
    for k in 0..40 {
        let y = 0.5 + f64::from(k) * 0.5;
        fused(&mut map, y, 3.0 + f64::from(k), &[]);
        assert!(
            map.remembered()
                .iter()
                .all(|&(_, wy, _)| wy >= y - settings.behind_m - 0.03 && wy <= y + settings.ahead_m + 0.03)
        );
    }
    assert_eq!(map.capacity(), capacity);
}

#[test]
fn a_floor_point_past_an_edge_marks_the_cell_its_ray_meets_the_floor_in() {
    // 2 cm below the floor, 1.02 m ahead: a pixel past a drop's edge taken for floor. Its
    // ray from the camera meets the floor about 2 cm nearer, in the cell before.
    let mut map = TerrainMap::new(&planner_api::Checked::<MemorySettings>::default());
    let mut a = frame(0.0, &[]);
    let h = a.frame.camera_height_m;
    a.floor_robot = vec![Vector3::new(0.1, 1.02, -0.02)];
    a.drops_robot.clear();
    a.obstacles.clear();
    let at = |t_s| Odometry {
        pelvis_y_m: 0.0,
        yaw_rad: 0.0,
        t_s,
    };
    map.fuse(&a, at(0.0));
    // A frame that sees nothing: every cell is remembered.
    a.floor_robot.clear();
    map.fuse(&a, at(0.1));
    let floor: Vec<(f64, f64)> = map
        .remembered()
        .into_iter()
        .filter(|c| c.2 == Terrain::Floor)
        .map(|c| (c.0, c.1))
        .collect();
    let c = planner_api::Checked::<MemorySettings>::default().cell_m;
    let expected_y = 1.02 * h / (h + 0.02);
    assert_eq!(floor.len(), 1, "{floor:?}");
    assert!(
        (floor[0].1 - ((expected_y / c).floor() + 0.5) * c).abs() < 1e-9,
        "{floor:?}"
    );
    assert!(floor[0].1 < 1.0, "{floor:?}: past the edge");
}
