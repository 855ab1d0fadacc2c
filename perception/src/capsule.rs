//! A capsule, the solid of a leg segment: the walker's legs as the self-filter removes
//! them and as the synthetic camera sees them.

use nalgebra::Vector3;

/// A capsule (the solid of a leg segment): the points within `radius_m` of the segment
/// `a`–`b`, robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis (m).
    pub a: Vector3<f64>,
    /// The other end (m).
    pub b: Vector3<f64>,
    /// Radius (m).
    pub radius_m: f64,
}

impl Capsule {
    /// The same solid seen from `forward_m` further along y (moved back by it).
    pub fn moved_back(&self, forward_m: f64) -> Self {
        let shift = Vector3::new(0.0, forward_m, 0.0);
        Self {
            a: self.a - shift,
            b: self.b - shift,
            ..*self
        }
    }

    /// Distance from `p` to the surface (negative inside, m).
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
        (p - (self.a + ab * t)).norm() - self.radius_m
    }

    /// The ray parameter `s` of the first hit of `origin + s·dir`, if any (s > 0): the
    /// nearest of the side's and the two end spheres' hits.
    pub fn hit(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let len = dir.norm();
        let rd = dir / len;
        let r2 = self.radius_m * self.radius_m;
        let (ba, oa) = (self.b - self.a, origin - self.a);
        let (baba, bard, baoa) = (ba.norm_squared(), ba.dot(&rd), ba.dot(&oa));
        let (rdoa, oaoa) = (rd.dot(&oa), oa.norm_squared());
        let mut best = f64::INFINITY;
        let a = baba - bard * bard;
        let b = baba * rdoa - baoa * bard;
        let c = baba * oaoa - baoa * baoa - r2 * baba;
        let h = b * b - a * c;
        if a > 1e-12 && h >= 0.0 {
            let t = (-b - h.sqrt()) / a;
            let y = baoa + t * bard;
            if t > 0.0 && y > 0.0 && y < baba {
                best = t;
            }
        }
        for centre in [self.a, self.b] {
            let oc = origin - centre;
            let (bb, cc) = (rd.dot(&oc), oc.norm_squared() - r2);
            let hh = bb * bb - cc;
            if hh >= 0.0 {
                let t = -bb - hh.sqrt();
                if t > 0.0 {
                    best = best.min(t);
                }
            }
        }
        best.is_finite().then_some(best / len)
    }
}
