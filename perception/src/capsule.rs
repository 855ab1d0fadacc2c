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

    /// Spheres whose union holds the whole solid, each about one and a half radii across:
    /// tighter than one sphere around it for a long segment seen from near by.
    pub fn bounding_spheres(&self) -> impl Iterator<Item = (Vector3<f64>, f64)> + '_ {
        let length = (self.b - self.a).norm();
        let n = (length / self.radius_m.max(1e-3)).ceil().clamp(1.0, 64.0) as usize;
        let step = length / n as f64;
        // Each sphere covers its piece of the axis and the radius around it.
        let radius_m = (step / 2.0 + self.radius_m) * (1.0 + 1e-9) + 1e-9;
        (0..n).map(move |k| {
            let t = (k as f64 + 0.5) / n as f64;
            (self.a + (self.b - self.a) * t, radius_m)
        })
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
        self.seen_from(origin).hit(dir)
    }

    /// The capsule as the rays from `origin` meet it: what does not depend on a ray's
    /// direction computed once, for the many rays of a frame.
    pub fn seen_from(&self, origin: &Vector3<f64>) -> SeenCapsule {
        let r2 = self.radius_m * self.radius_m;
        let (ba, oa, ob) = (self.b - self.a, origin - self.a, origin - self.b);
        let (baba, baoa, oaoa) = (ba.norm_squared(), ba.dot(&oa), oa.norm_squared());
        SeenCapsule {
            ba,
            oa,
            ob,
            baba,
            baoa,
            side_c: baba * oaoa - baoa * baoa - r2 * baba,
            end_a_c: oaoa - r2,
            end_b_c: ob.norm_squared() - r2,
        }
    }
}

/// A [`Capsule`] seen from one point: [`SeenCapsule::hit`] is [`Capsule::hit`] from that
/// point, with the terms that do not depend on the ray's direction computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeenCapsule {
    ba: Vector3<f64>,
    oa: Vector3<f64>,
    ob: Vector3<f64>,
    baba: f64,
    baoa: f64,
    side_c: f64,
    end_a_c: f64,
    end_b_c: f64,
}

impl SeenCapsule {
    /// The ray parameter `s` of the first hit of `origin + s·dir`, if any (s > 0): the
    /// nearest of the side's and the two end spheres' hits.
    pub fn hit(&self, dir: &Vector3<f64>) -> Option<f64> {
        let len = dir.norm();
        self.hit_along(&(dir / len), len)
    }

    /// [`SeenCapsule::hit`] of the ray `rd · len` given as its unit direction `rd` and
    /// length `len`.
    pub fn hit_along(&self, rd: &Vector3<f64>, len: f64) -> Option<f64> {
        let (baba, baoa) = (self.baba, self.baoa);
        let (bard, rdoa) = (self.ba.dot(rd), rd.dot(&self.oa));
        let mut best = f64::INFINITY;
        let a = baba - bard * bard;
        let b = baba * rdoa - baoa * bard;
        let h = b * b - a * self.side_c;
        if a > 1e-12 && h >= 0.0 {
            let t = (-b - h.sqrt()) / a;
            let y = baoa + t * bard;
            if t > 0.0 && y > 0.0 && y < baba {
                best = t;
            }
        }
        for (bb, cc) in [(rdoa, self.end_a_c), (rd.dot(&self.ob), self.end_b_c)] {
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

/// The directions from a point in which something can be seen: a cone around a unit axis,
/// or every direction (the point inside it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    axis: Vector3<f64>,
    cos_half: f64,
    sin_half: f64,
    every: bool,
}

impl Cone {
    /// The directions from `origin` to the sphere at `centre` of `radius_m`.
    pub fn of_sphere(origin: &Vector3<f64>, centre: &Vector3<f64>, radius_m: f64) -> Self {
        let to = centre - origin;
        let d = to.norm();
        if d <= radius_m || d == 0.0 {
            return Self::every();
        }
        let sin_half = radius_m / d;
        Self {
            axis: to / d,
            cos_half: (1.0 - sin_half * sin_half).sqrt(),
            sin_half,
            every: false,
        }
    }

    /// The cone `axis` (unit) out to `half_rad` (at most a right angle).
    pub fn around(axis: Vector3<f64>, half_rad: f64) -> Self {
        let half = half_rad.clamp(0.0, std::f64::consts::FRAC_PI_2);
        Self {
            axis,
            cos_half: half.cos(),
            sin_half: half.sin(),
            every: false,
        }
    }

    /// Every direction.
    pub fn every() -> Self {
        Self {
            axis: Vector3::z(),
            cos_half: -1.0,
            sin_half: 0.0,
            every: true,
        }
    }

    /// Whether the unit direction `unit` lies in it (a hair wide, for rounding).
    pub fn contains(&self, unit: &Vector3<f64>) -> bool {
        self.every || unit.dot(&self.axis) >= self.cos_half - 1e-9
    }

    /// Whether some direction lies in both (a hair wide, for rounding).
    pub fn meets(&self, other: &Cone) -> bool {
        // cos(h1 + h2), both half angles at most a right angle.
        let cos_sum = self.cos_half * other.cos_half - self.sin_half * other.sin_half;
        self.every || other.every || self.axis.dot(&other.axis) >= cos_sum - 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point of a capsule lies in one of its bounding spheres, and their cones seen
    /// from a point hold every ray that hits it while ruling out most that do not.
    #[test]
    fn the_bounding_spheres_never_rule_out_a_hit() {
        let c = Capsule {
            a: Vector3::new(0.1, 1.0, 0.2),
            b: Vector3::new(0.1, 1.2, 0.7),
            radius_m: 0.05,
        };
        let origin = Vector3::new(0.0, 0.0, 1.0);
        // Every point of the solid lies in one of its bounding spheres.
        let spheres: Vec<_> = c.bounding_spheres().collect();
        assert!(spheres.len() > 3, "{spheres:?}");
        for i in 0..=50 {
            for j in 0..24 {
                let t = f64::from(i) / 50.0;
                let axis = c.a + (c.b - c.a) * t;
                let phi = f64::from(j) * std::f64::consts::TAU / 24.0;
                let p = axis + Vector3::new(phi.cos(), 0.0, phi.sin()) * c.radius_m;
                assert!(
                    spheres.iter().any(|(o, r)| (p - o).norm() <= *r),
                    "{p:?} outside every bounding sphere"
                );
            }
        }
        let along = (c.b - c.a).normalize();
        for end in [c.a - along * c.radius_m, c.b + along * c.radius_m] {
            assert!(spheres.iter().any(|(o, r)| (end - o).norm() <= *r), "{end:?}");
        }
        // The cones of the spheres from a point hold every ray that hits the solid.
        let cones: Vec<Cone> = spheres
            .iter()
            .map(|(o, r)| Cone::of_sphere(&origin, o, *r))
            .collect();
        let (mut hits, mut ruled_out) = (0, 0);
        for i in 0..200 {
            for j in 0..200 {
                let dir = Vector3::new(-0.5 + f64::from(i) / 200.0, 1.0, -1.0 + f64::from(j) / 100.0);
                let unit = dir.normalize();
                let may = cones.iter().any(|k| k.contains(&unit));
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
        assert!(!cones.iter().any(|k| k.contains(&Vector3::new(0.0, -1.0, 0.0))));
        let narrow = Cone::around(Vector3::y(), 0.1);
        assert!(narrow.meets(&Cone::around(
            Vector3::new(0.0, 0.19f64.cos(), 0.19f64.sin()),
            0.1
        )));
        assert!(!narrow.meets(&Cone::around(
            Vector3::new(0.0, 0.25f64.cos(), 0.25f64.sin()),
            0.1
        )));
    }
}
