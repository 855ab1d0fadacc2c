#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use super::*;
use planner_api::Checked;

#[test]
fn bad_settings_are_named() {
    let e = Checked::new(MemorySettings {
        max_age_s: f64::NAN,
        ..MemorySettings::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("max_age_s"), "{e}");
}

#[test]
fn the_cell_floor_saturates_at_the_i32_edges() {
    // `planner_api::floor_i64` is tested against `f64::floor` itself; here the clamp to
    // the cells' `i32`.
    for v in [
        -0.5,
        f64::from(i32::MAX),
        f64::from(i32::MAX) + 0.5,
        f64::from(i32::MIN),
        f64::from(i32::MIN) - 0.5,
        1e20,
        -1e20,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ] {
        assert_eq!(super::floor_i32(v), v.floor() as i32, "{v}");
    }
}
