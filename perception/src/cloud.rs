//! Point clouds in the camera frame, and the camera frame conventions.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// A cloud of finite points (m) in the input camera frame, as `f32` like the sensors.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// The points.
    pub points: Vec<[f32; 3]>,
    /// Points or pixels of the input dropped as invalid: NaN, (0, 0, 0), a depth of 0 or
    /// 65535 (RealSense's two marks of no depth).
    pub invalid: usize,
    /// The angle between neighbouring pixels' rays (rad), `1/√(fx·fy)`, when the source
    /// knows it (a depth image, the synthetic camera): what a surface's point density at a
    /// range is judged against ([`crate::obstacles`]).
    pub pixel_pitch_rad: Option<f64>,
}

impl PointCloud {
    /// The cloud of `points`, none dropped.
    pub fn new(points: Vec<[f32; 3]>) -> Self {
        Self {
            points,
            invalid: 0,
            pixel_pitch_rad: None,
        }
    }

    /// The same cloud, its pixels `pitch_rad` apart.
    pub fn with_pixel_pitch(self, pitch_rad: f64) -> Self {
        Self {
            pixel_pitch_rad: Some(pitch_rad),
            ..self
        }
    }

    /// Keeps the finite, non-zero points of `raw` (NaN marks an invalid pixel in an
    /// organized cloud; (0, 0, 0) a pixel without depth), counting the others.
    pub fn from_raw(raw: impl IntoIterator<Item = [f32; 3]>) -> Self {
        let mut invalid = 0;
        let points = raw
            .into_iter()
            .filter(|p| {
                let valid = is_valid(p);
                invalid += usize::from(!valid);
                valid
            })
            .collect();
        Self {
            points,
            invalid,
            pixel_pitch_rad: None,
        }
    }

    /// Drops the points [`PointCloud::from_raw`] would not keep, in place, counting them
    /// as invalid.
    pub fn drop_invalid(&mut self) {
        let before = self.points.len();
        self.points.retain(is_valid);
        self.invalid += before - self.points.len();
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// A measured point: finite and not (0, 0, 0).
fn is_valid(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite()) && p.iter().any(|&v| v != 0.0)
}

/// How the input cloud's axes relate to the camera.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrameConvention {
    /// RealSense optical frame: x right, y down, z forward.
    #[default]
    Optical,
    /// ROS `camera_link`: x forward, y left, z up.
    CameraLink,
    /// An explicit rotation: the rows of `optical_from_input` (must be a rotation).
    Explicit([[f64; 3]; 3]),
}

impl FrameConvention {
    /// Rotation taking input-frame vectors to the optical frame.
    pub fn optical_from_input(self) -> Rotation3<f64> {
        match self {
            FrameConvention::Optical => Rotation3::identity(),
            // optical x = −link y, optical y = −link z, optical z = link x.
            FrameConvention::CameraLink => Rotation3::from_matrix_unchecked(Matrix3::new(
                0.0, -1.0, 0.0, //
                0.0, 0.0, -1.0, //
                1.0, 0.0, 0.0,
            )),
            FrameConvention::Explicit(m) => {
                Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| m[i][j]))
            }
        }
    }

    /// Checks that an explicit matrix is a rotation.
    pub fn validate(&self) -> Result<(), String> {
        let r = self.optical_from_input().into_inner();
        let err = (r.transpose() * r - Matrix3::identity()).abs().max();
        if err > 1e-6 || (r.determinant() - 1.0).abs() > 1e-6 {
            return Err(format!(
                "frame matrix is not a rotation (orthogonality error {err:.2e}, det {:.4})",
                r.determinant()
            ));
        }
        Ok(())
    }

    /// The camera's forward axis in the input frame.
    pub fn forward(self) -> Vector3<f64> {
        self.optical_from_input().inverse() * Vector3::z()
    }
}
