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

    /// The smallest sphere around the whole solid: a ray that misses it misses the capsule.
    pub fn bounds(&self) -> Bounds {
        let radius_m = (self.b - self.a).norm() / 2.0 + self.radius_m;
        // A hair wider, so that rounding never rules out a ray `hit` would find.
        let radius_m = radius_m * (1.0 + 1e-9) + 1e-9;
        Bounds {
            centre: (self.a + self.b) / 2.0,
            radius_sq: radius_m * radius_m,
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

/// A sphere around a capsule ([`Capsule::bounds`]), to rule out the rays and points far
/// from it before the exact tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    centre: Vector3<f64>,
    radius_sq: f64,
}

impl Bounds {
    /// Whether the ray `origin + s·dir`, s > 0, can meet the sphere.
    pub fn may_hit(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> bool {
        let oc = self.centre - origin;
        let (along, oc2) = (oc.dot(dir), oc.norm_squared());
        if oc2 <= self.radius_sq {
            return true;
        }
        // The sphere wholly behind the origin, or the ray's nearest approach outside it.
        along > 0.0 && oc2 - along * along / dir.norm_squared() <= self.radius_sq
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every ray the exact test finds a hit for passes the bounding sphere's test, and the
    /// sphere rules out rays that pass far from the solid or start beyond it.
    #[test]
    fn the_bounds_never_rule_out_a_hit() {
        let c = Capsule {
            a: Vector3::new(0.1, 1.0, 0.2),
            b: Vector3::new(0.1, 1.2, 0.7),
            radius_m: 0.05,
        };
        let bounds = c.bounds();
        let origin = Vector3::new(0.0, 0.0, 1.0);
        let (mut hits, mut ruled_out) = (0, 0);
        for i in 0..200 {
            for j in 0..200 {
                let dir = Vector3::new(-0.5 + f64::from(i) / 200.0, 1.0, -1.0 + f64::from(j) / 100.0);
                let may = bounds.may_hit(&origin, &dir);
                if c.hit(&origin, &dir).is_some() {
                    hits += 1;
                    assert!(may, "{dir:?} hits but was ruled out");
                }
                ruled_out += usize::from(!may);
            }
        }
        assert!(
            hits > 100 && ruled_out > 30_000,
            "{hits} hits, {ruled_out} ruled out"
        );
        // Looking away from it.
        assert!(!bounds.may_hit(&origin, &Vector3::new(0.0, -1.0, 0.0)));
    }
}
