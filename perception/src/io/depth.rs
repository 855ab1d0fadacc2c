//! Depth images: 16-bit depth (PNG or a raw buffer) with pinhole intrinsics, deprojected
//! to a cloud in the optical frame: `x = (u − cx)·z/fx`, `y = (v − cy)·z/fy`,
//! `z = depth·scale`. Zero depth and 65535 (RealSense's two marks of no measurement) are
//! dropped and counted in [`PointCloud::invalid`].

use std::path::Path;

use serde::Deserialize;

use super::{LoadError, read};
use crate::PointCloud;

/// Pinhole intrinsics of a depth image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthIntrinsics {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Focal length x (px).
    pub fx: f64,
    /// Focal length y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Metres per depth unit (RealSense, Open3D: 0.001).
    pub depth_scale_m: f64,
}

#[derive(Deserialize)]
struct IntrinsicsFile {
    width: usize,
    height: usize,
    /// Open3D's layout: a column-major 3×3 matrix.
    intrinsic_matrix: Option<[f64; 9]>,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    depth_scale: Option<f64>,
}

impl DepthIntrinsics {
    /// A pinhole of the given size and field of view, principal point at the centre,
    /// millimetre depth units.
    pub fn from_fov(width: usize, height: usize, hfov_deg: f64, vfov_deg: f64) -> Self {
        Self {
            width,
            height,
            fx: width as f64 / 2.0 / (hfov_deg.to_radians() / 2.0).tan(),
            fy: height as f64 / 2.0 / (vfov_deg.to_radians() / 2.0).tan(),
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            depth_scale_m: 0.001,
        }
    }

    /// Reads intrinsics JSON: Open3D's `{width, height, intrinsic_matrix}` (column-major)
    /// or `{width, height, fx, fy, cx, cy}`; `depth_scale` (m per unit) defaults to 0.001.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let bytes = read(path)?;
        let f: IntrinsicsFile = serde_json::from_slice(&bytes)
            .map_err(|e| LoadError::format(path, format!("bad intrinsics: {e}")))?;
        let (fx, fy, cx, cy) = match (f.intrinsic_matrix, f.fx, f.fy, f.cx, f.cy) {
            (Some(m), ..) => (m[0], m[4], m[6], m[7]),
            (None, Some(fx), Some(fy), Some(cx), Some(cy)) => (fx, fy, cx, cy),
            _ => {
                return Err(LoadError::format(
                    path,
                    "intrinsics need intrinsic_matrix or fx, fy, cx, cy",
                ));
            }
        };
        let k = Self {
            width: f.width,
            height: f.height,
            fx,
            fy,
            cx,
            cy,
            depth_scale_m: f.depth_scale.unwrap_or(0.001),
        };
        k.validate().map_err(|r| LoadError::format(path, r))?;
        Ok(k)
    }

    fn validate(&self) -> Result<(), String> {
        for (k, v) in [
            ("fx", self.fx),
            ("fy", self.fy),
            ("depth_scale", self.depth_scale_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("intrinsics `{k}` = {v} must be finite and > 0"));
            }
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) || self.width == 0 || self.height == 0 {
            return Err("intrinsics need a finite principal point and a non-empty image".into());
        }
        Ok(())
    }

    /// The angle between neighbouring pixels' rays at the image centre (rad): `1/√(fx·fy)`.
    pub fn pixel_pitch_rad(&self) -> f64 {
        1.0 / (self.fx * self.fy).sqrt()
    }

    /// Deprojects a row-major depth buffer of `width × height` values.
    pub fn deproject(&self, depth: &[u16]) -> Result<PointCloud, String> {
        let mut cloud = PointCloud::default();
        self.deproject_into(depth, &mut cloud)?;
        Ok(cloud)
    }

    /// [`DepthIntrinsics::deproject`] into `cloud`, its buffer kept.
    pub fn deproject_into(&self, depth: &[u16], cloud: &mut PointCloud) -> Result<(), String> {
        self.validate()?;
        if depth.len() != self.width * self.height {
            return Err(format!(
                "depth buffer has {} values, the intrinsics say {}×{}",
                depth.len(),
                self.width,
                self.height
            ));
        }
        cloud.points.clear();
        cloud.invalid = 0;
        cloud.pixel_pitch_rad = Some(self.pixel_pitch_rad());
        for (i, &d) in depth.iter().enumerate() {
            if d == 0 || d == u16::MAX {
                cloud.invalid += 1;
                continue;
            }
            let (u, v) = ((i % self.width) as f64, (i / self.width) as f64);
            let z = f64::from(d) * self.depth_scale_m;
            cloud.points.push([
                ((u - self.cx) * z / self.fx) as f32,
                ((v - self.cy) * z / self.fy) as f32,
                z as f32,
            ]);
        }
        cloud.drop_invalid();
        Ok(())
    }
}

/// A 16-bit depth image: `width × height` raw values, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImage {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Raw depth values (units of the intrinsics' `depth_scale_m`; 0 = no depth).
    pub depth: Vec<u16>,
}

impl DepthImage {
    /// The depth image a pinhole camera `k` makes of `cloud` (optical frame): each point in
    /// front of the camera projected to its pixel, the nearest kept, its depth rounded to
    /// `depth_scale_m`; pixels without a point, or beyond the 16-bit range, have no depth.
    /// A cloud from [`DepthIntrinsics::deproject`] comes back to its image.
    pub fn from_cloud(cloud: &PointCloud, k: &DepthIntrinsics) -> Self {
        let mut depth = vec![0u16; k.width * k.height];
        for p in &cloud.points {
            let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            if z.is_nan() || z <= 0.0 {
                continue;
            }
            let (u, v) = ((x * k.fx / z + k.cx).round(), (y * k.fy / z + k.cy).round());
            let d = (z / k.depth_scale_m).round();
            if !((0.0..k.width as f64).contains(&u)
                && (0.0..k.height as f64).contains(&v)
                && (1.0..f64::from(u16::MAX)).contains(&d))
            {
                continue;
            }
            let at = &mut depth[v as usize * k.width + u as usize];
            if *at == 0 || (d as u16) < *at {
                *at = d as u16;
            }
        }
        Self {
            width: k.width,
            height: k.height,
            depth,
        }
    }
}

/// Reads a 16-bit grayscale depth PNG.
pub fn read_depth_png(path: &Path) -> Result<DepthImage, LoadError> {
    let bytes = read(path)?;
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder
        .read_info()
        .map_err(|e| LoadError::format(path, format!("bad PNG: {e}")))?;
    let info = reader.info();
    if info.bit_depth != png::BitDepth::Sixteen || info.color_type != png::ColorType::Grayscale {
        return Err(LoadError::format(
            path,
            format!(
                "expected 16-bit grayscale depth, found {:?} {:?}",
                info.bit_depth, info.color_type
            ),
        ));
    }
    let (width, height) = (info.width as usize, info.height as usize);
    let mut buf = vec![
        0u8;
        reader
            .output_buffer_size()
            .ok_or_else(|| LoadError::format(path, "image too large"))?
    ];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| LoadError::format(path, format!("bad PNG data: {e}")))?;
    let depth = buf[..frame.buffer_size()]
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect();
    Ok(DepthImage { width, height, depth })
}

/// Loads a 16-bit grayscale depth PNG and deprojects it.
pub fn load_depth_png(path: &Path, intrinsics: &DepthIntrinsics) -> Result<PointCloud, LoadError> {
    let DepthImage {
        width: w,
        height: h,
        depth,
    } = read_depth_png(path)?;
    if (w, h) != (intrinsics.width, intrinsics.height) {
        return Err(LoadError::format(
            path,
            format!(
                "image is {w}×{h}, intrinsics are {}×{}",
                intrinsics.width, intrinsics.height
            ),
        ));
    }
    let cloud = intrinsics
        .deproject(&depth)
        .map_err(|r| LoadError::format(path, r))?;
    if cloud.is_empty() {
        return Err(LoadError::NoFinitePoints {
            path: path.to_owned(),
            total: depth.len(),
        });
    }
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report
    use super::*;

    /// A frame of a floor 1 m under a level camera, every pixel's ray cut with it in
    /// closed form.
    fn floor_frame(k: &DepthIntrinsics) -> PointCloud {
        let mut points = Vec::new();
        for v in 0..k.height {
            for u in 0..k.width {
                let dy = (v as f64 - k.cy) / k.fy;
                if dy > 0.05 {
                    let t = 1.0 / dy;
                    let dx = (u as f64 - k.cx) / k.fx;
                    points.push([(dx * t) as f32, 1.0, t as f32]);
                }
            }
        }
        PointCloud::from_raw(points)
    }

    /// A frame through its depth image and back: every point returns to its pixel,
    /// within half a depth unit along its ray.
    #[test]
    fn a_cloud_comes_back_from_its_depth_image() {
        let k = DepthIntrinsics::from_fov(424, 240, 87.0, 58.0);
        let cloud = floor_frame(&k);
        let image = DepthImage::from_cloud(&cloud, &k);
        let back = k.deproject(&image.depth).unwrap();
        assert_eq!(back.points.len(), cloud.points.len());
        let mut a = cloud.points.clone();
        let mut b = back.points.clone();
        let key = |p: &[f32; 3]| {
            (
                (f64::from(p[0]) * k.fx / f64::from(p[2]) + k.cx).round() as i64,
                (f64::from(p[1]) * k.fy / f64::from(p[2]) + k.cy).round() as i64,
            )
        };
        a.sort_by_key(key);
        b.sort_by_key(key);
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).abs()).fold(0.0_f32, f32::max))
            .fold(0.0_f32, f32::max);
        assert!(f64::from(worst) <= 0.5 * k.depth_scale_m * 1.01 + 1e-6, "{worst}");
        // A point behind the camera or off the image has no pixel.
        let odd = PointCloud::from_raw(vec![[0.0, 0.0, -1.0], [100.0, 0.0, 1.0], [0.0, 0.0, 1.0]]);
        let image = DepthImage::from_cloud(&odd, &k);
        assert_eq!(image.depth.iter().filter(|&&d| d > 0).count(), 1);
    }
}
