//! The robot frame (DESIGN.md): origin on the floor under the camera, x right,
//! y forward, z up. Built from the fitted plane: z = the plane normal pointing to the
//! camera, y = the camera's forward axis projected on the plane, x = y × z, origin = the
//! camera centre projected on the plane. With a camera that only pitches this is the
//! thesis's rotation (§2.3.5); it stays right when the camera also rolls.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::{FrameConvention, GroundPlane, PerceptionError};

/// The camera's pose over the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFrame {
    /// Maps input-frame points to robot-frame points.
    pub robot_from_camera: Isometry3<f64>,
    /// Camera height above the floor (m).
    pub camera_height_m: f64,
    /// Angle of the camera's forward axis below the horizontal (rad).
    pub tilt_rad: f64,
}

impl RobotFrame {
    /// The frame of `plane` for a camera whose axes follow `convention`.
    pub fn from_plane(plane: &GroundPlane, convention: FrameConvention) -> Result<Self, PerceptionError> {
        Self::from_normal(&plane.normal, plane.offset_m, convention)
    }

    /// The frame of the plane of unit `normal` (pointing to the camera) and `offset_m`.
    pub fn from_normal(
        normal: &Unit<Vector3<f64>>,
        offset_m: f64,
        convention: FrameConvention,
    ) -> Result<Self, PerceptionError> {
        let z = normal.into_inner();
        let forward = convention.forward();
        let along = forward - z * forward.dot(&z);
        let y = along
            .try_normalize(1e-6)
            .ok_or_else(|| PerceptionError::NoPlane {
                reason: "the camera looks straight at the plane: no forward direction on the floor".into(),
            })?;
        let x = y.cross(&z);
        // Rows of the rotation are the robot axes expressed in the input frame.
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
            x.transpose(),
            y.transpose(),
            z.transpose(),
        ]));
        let origin = -z * offset_m;
        let translation = Translation3::from(-(rot * origin));
        Ok(Self {
            robot_from_camera: Isometry3::from_parts(translation, UnitQuaternion::from_rotation_matrix(&rot)),
            camera_height_m: offset_m,
            tilt_rad: (-forward.dot(&z)).clamp(-1.0, 1.0).asin(),
        })
    }

    /// Where the camera's ray through the robot-frame point `p` meets the floor, for a
    /// point below it (`p` itself otherwise): [`along_ray_to_floor`] from this camera.
    pub fn along_ray_to_floor(&self, p: &Vector3<f64>) -> Vector3<f64> {
        along_ray_to_floor(self.camera_height_m, p)
    }

    /// A point in the robot frame.
    pub fn to_robot(&self, p: &[f64; 3]) -> Vector3<f64> {
        (self.robot_from_camera * nalgebra::Point3::from(Vector3::from(*p))).coords
    }

    /// Splits the voxel centroids (input frame) by the plane: the floor (`plane`'s
    /// inliers) in the robot frame, the indices of the other voxels standing more than
    /// `min_height_m` above the floor (the obstacle voxels), and the robot-frame
    /// centroids more than `max_drop_m` below it (a hole, a step down).
    pub fn split(
        &self,
        centroids: &[[f64; 3]],
        plane: &GroundPlane,
        min_height_m: f64,
        max_drop_m: f64,
    ) -> Split {
        let mut out = Split::default();
        self.split_into(
            centroids,
            plane,
            min_height_m,
            max_drop_m,
            &mut Vec::new(),
            &mut out,
        );
        out
    }

    /// [`Self::split`] into `out`'s buffers (cleared first), `inlier` a buffer.
    pub(crate) fn split_into(
        &self,
        centroids: &[[f64; 3]],
        plane: &GroundPlane,
        min_height_m: f64,
        max_drop_m: f64,
        inlier: &mut Vec<bool>,
        out: &mut Split,
    ) {
        inlier.clear();
        inlier.resize(centroids.len(), false);
        for &i in &plane.inliers {
            inlier[i] = true;
        }
        out.floor.clear();
        out.floor.reserve(plane.inliers.len());
        out.obstacle_voxels.clear();
        out.drops.clear();
        for (i, c) in centroids.iter().enumerate() {
            let r = self.to_robot(c);
            if inlier[i] {
                out.floor.push(r);
            } else if r.z > min_height_m {
                out.obstacle_voxels.push(i);
            } else if r.z < -max_drop_m {
                out.drops.push(r);
            }
        }
    }
}

/// Where the ray from a camera `camera_height_m` over the robot frame's origin (where
/// [`RobotFrame`] puts it) through the point `p` meets the floor, for a point below the
/// floor (`p` itself otherwise, and for a camera not above the floor). A depth camera
/// mixes the two surfaces at an edge: past a drop's edge its pixels lie on the rays that
/// graze it, below the floor and farther out, and those still within the floor's band are
/// taken for floor. Taken back along its ray, such a point lies at the edge; it never moves
/// farther from the camera.
pub fn along_ray_to_floor(camera_height_m: f64, p: &Vector3<f64>) -> Vector3<f64> {
    let h = camera_height_m;
    if h > 0.0 && p.z < 0.0 {
        // The ray from (0, 0, h) through p meets z = 0 at h / (h − z) of the way.
        let s = h / (h - p.z);
        Vector3::new(p.x * s, p.y * s, 0.0)
    } else {
        *p
    }
}

/// The voxels by where they stand: [`RobotFrame::split`].
#[derive(Debug, Clone, Default)]
pub struct Split {
    /// Floor centroids, robot frame.
    pub floor: Vec<Vector3<f64>>,
    /// Indices of the voxels above the floor.
    pub obstacle_voxels: Vec<usize>,
    /// Centroids below the floor, robot frame.
    pub drops: Vec<Vector3<f64>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pitched_camera_frame() {
        // Optical camera 1 m up, pitched 35° down: floor normal (0, −cos35, −sin35), d = 1.
        let a = 35f64.to_radians();
        let plane = GroundPlane {
            normal: Unit::new_unchecked(Vector3::new(0.0, -a.cos(), -a.sin())),
            offset_m: 1.0,
            inliers: vec![],
            inliers_before_refit: 0,
            iterations: 0,
        };
        let f = RobotFrame::from_plane(&plane, FrameConvention::Optical).unwrap();
        assert!((f.tilt_rad - a).abs() < 1e-12);
        // The camera sits 1 m above the origin.
        let cam = f.to_robot(&[0.0, 0.0, 0.0]);
        assert!((cam - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        // A floor point straight ahead along the optical axis.
        let ahead = Vector3::new(0.0, 0.0, 1.0 / a.sin());
        let r = f.to_robot(&[ahead.x, ahead.y, ahead.z]);
        assert!(r.z.abs() < 1e-12 && (r.y - 1.0 / a.tan()).abs() < 1e-12 && r.x.abs() < 1e-12);
        // Optical +x (right) maps to robot +x.
        let right = f.to_robot(&[1.0, 0.0, 0.0]) - cam;
        assert!(right.x > 0.99);
    }
}
