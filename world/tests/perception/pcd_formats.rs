//! The PCD paths beyond the shipped binary files: `binary_compressed` against its
//! `binary` twin, `ascii` (pcd-rs's reader) and `F 8` coordinates (our binary reader),
//! with fields before and after x, y, z and invalid points, against the cloud they were
//! written from.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::path::{Path, PathBuf};

use perception::io::load_pcd;

fn shared(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(rel)
}

fn bits(points: &[[f32; 3]]) -> Vec<[u32; 3]> {
    points.iter().map(|p| p.map(f32::to_bits)).collect()
}

#[test]
fn compressed_files_load_as_their_uncompressed_twins() {
    for stem in [
        "real/pcl_carpet_floor_bottles/milk_cartoon_all_small_clorox",
        "real/pcl_office_floor_chair/region_growing_rgb_tutorial",
    ] {
        let compressed = load_pcd(&shared(&format!("{stem}.pcd"))).unwrap();
        let plain = load_pcd(&shared(&format!("{stem}.uncompressed.pcd"))).unwrap();
        assert!(compressed.len() > 100_000, "{stem}: {} points", compressed.len());
        assert_eq!(bits(&compressed.points), bits(&plain.points), "{stem}");
    }
}

/// 3000 points of a real frame, and one invalid point (NaN x) in the middle.
fn sample() -> Vec<[f32; 3]> {
    let cloud = load_pcd(&shared("synthetic/scene_r424x240_binary.pcd")).unwrap();
    let mut points: Vec<[f32; 3]> = cloud.points.iter().step_by(30).take(3000).copied().collect();
    points.insert(1500, [f32::NAN, 0.5, 1.0]);
    points
}

fn header(fields: &str, size: &str, kind: &str, n: usize, data: &str) -> String {
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {kind}\nCOUNT 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
}

fn load_written(dir: &Path, name: &str, bytes: &[u8]) -> Vec<[f32; 3]> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    load_pcd(&path).unwrap().points
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("exoplan-pcd-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn ascii_with_extra_fields_loads_the_written_points() {
    let points = sample();
    let mut text = header(
        "intensity x y z rgb",
        "4 4 4 4 4",
        "F F F F U",
        points.len(),
        "ascii",
    );
    for (i, p) in points.iter().enumerate() {
        // Display prints the shortest decimal that reads back to the same f32; PCL writes
        // invalid points as "nan".
        let c = |v: f32| {
            if v.is_nan() {
                "nan".to_string()
            } else {
                v.to_string()
            }
        };
        text.push_str(&format!(
            "{} {} {} {} {}\n",
            i % 7,
            c(p[0]),
            c(p[1]),
            c(p[2]),
            4_278_190_080u32
        ));
    }
    let dir = scratch("ascii");
    let loaded = load_written(&dir, "a.pcd", text.as_bytes());
    let valid: Vec<[f32; 3]> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    assert_eq!(loaded.len(), points.len() - 1, "the NaN point is dropped");
    assert_eq!(bits(&loaded), bits(&valid));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn double_coordinates_load_the_written_points() {
    let points = sample();
    let valid: Vec<[f32; 3]> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    let dir = scratch("f64");
    // All three coordinates doubles, behind a label; then only y a float between doubles.
    for (name, sizes, kinds) in [
        ("d.pcd", [8, 8, 8], "U F F F U"),
        ("m.pcd", [8, 4, 8], "U F F F U"),
    ] {
        let size = format!("4 {} {} {} 4", sizes[0], sizes[1], sizes[2]);
        let mut bytes = header("label x y z rgba", &size, kinds, points.len(), "binary").into_bytes();
        for (i, p) in points.iter().enumerate() {
            bytes.extend_from_slice(&(i as u32).to_le_bytes());
            for (v, s) in p.iter().zip(sizes) {
                if s == 8 {
                    bytes.extend_from_slice(&f64::from(*v).to_le_bytes());
                } else {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
            bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        }
        let loaded = load_written(&dir, name, &bytes);
        assert_eq!(bits(&loaded), bits(&valid), "{name}");
        // One byte short is a named error, not a partial cloud.
        bytes.pop();
        std::fs::write(dir.join(name), &bytes).unwrap();
        let err = load_pcd(&dir.join(name)).unwrap_err().to_string();
        assert!(err.contains("truncated"), "{name}: {err}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
