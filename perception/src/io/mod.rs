//! Reading clouds: PCD (ascii, binary, binary_compressed) and PLY files, and 16-bit depth
//! images with their intrinsics.

mod depth;
mod pcd;
mod ply;

use std::path::{Path, PathBuf};

pub use depth::{DepthImage, DepthIntrinsics, load_depth_png, read_depth_png};
pub use pcd::load_pcd;
pub use ply::load_ply;

use crate::PointCloud;

/// A file that cannot be read as a cloud.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The file cannot be opened or read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file's contents are malformed or unsupported.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The file holds no finite point.
    #[error("{path}: no finite points ({total} points in the file)")]
    NoFinitePoints {
        /// The file.
        path: PathBuf,
        /// Points in the file.
        total: usize,
    },
}

impl LoadError {
    pub(crate) fn format(path: &Path, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_owned(),
            reason: reason.into(),
        }
    }
}

/// Loads a `.pcd` or `.ply` file by its extension.
pub fn load_cloud(path: &Path) -> Result<PointCloud, LoadError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("pcd") => load_pcd(path),
        Some("ply") => load_ply(path),
        _ => Err(LoadError::format(
            path,
            "unknown cloud format: expected a .pcd or .ply file",
        )),
    }
}

pub(crate) fn finish(path: &Path, raw: Vec<[f32; 3]>) -> Result<PointCloud, LoadError> {
    let total = raw.len();
    let cloud = PointCloud::from_raw(raw);
    if cloud.is_empty() {
        return Err(LoadError::NoFinitePoints {
            path: path.to_owned(),
            total,
        });
    }
    Ok(cloud)
}

pub(crate) fn read(path: &Path) -> Result<Vec<u8>, LoadError> {
    std::fs::read(path).map_err(|source| LoadError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Writes a cloud as a binary PCD file (fields x y z, `f32`).
pub fn write_pcd(path: &Path, cloud: &PointCloud) -> std::io::Result<()> {
    let n = cloud.len();
    let mut bytes = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    )
    .into_bytes();
    bytes.reserve(n * 12);
    for p in &cloud.points {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes)
}
