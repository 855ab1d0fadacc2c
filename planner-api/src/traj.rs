//! Trajectory primitives shared by every backend and by the kinematics.
//!
//! [`CubicPolyTraj`] has MATLAB `cubicpolytraj` semantics with zero velocity at every
//! waypoint: between waypoints `p_i` at `t_i` and `p_{i+1}` at `t_{i+1}` it is
//! `p_i + (p_{i+1} − p_i)·(3s² − 2s³)` with `s = (t − t_i)/(t_{i+1} − t_i)`. Each piece is
//! monotone, so a profile through `{0, h, 0}` peaks exactly at its middle waypoint.
//! Before the first and after the last waypoint the position is held.
//!
//! [`swing_y`] is the shared forward motion of the swing foot: a smoothstep from start to
//! goal that holds still for the first `lift_off_delay` fraction of the swing (the foot
//! lifts, then travels; DESIGN.md § reproducing the thesis's experiments).

use crate::{PlanError, Result};

/// Position and its first three time derivatives of a scalar trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kin1 {
    /// Position.
    pub pos: f64,
    /// Velocity (per second).
    pub vel: f64,
    /// Acceleration (per second²).
    pub acc: f64,
    /// Jerk (per second³).
    pub jerk: f64,
}

/// Piecewise cubic through waypoints with zero velocity at each (MATLAB `cubicpolytraj`
/// with zero velocity boundary conditions everywhere).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicPolyTraj {
    times_s: Vec<f64>,
    points: Vec<f64>,
    /// `1 / (t_{i+1} − t_i)` per piece: evaluation multiplies, never divides.
    inv_dt: Vec<f64>,
}

impl CubicPolyTraj {
    /// Builds the trajectory; times must be finite and strictly increasing.
    pub fn new(points: &[f64], times_s: &[f64]) -> Result<Self> {
        if points.len() != times_s.len() {
            return Err(PlanError::problem(
                "waypoints",
                points.len() as f64,
                format!("{} waypoints but {} times", points.len(), times_s.len()),
            ));
        }
        if points.len() < 2 {
            return Err(PlanError::problem(
                "waypoints",
                points.len() as f64,
                "need at least 2",
            ));
        }
        if let Some(&p) = points.iter().find(|p| !p.is_finite()) {
            return Err(PlanError::problem("waypoint", p, "not finite"));
        }
        if let Some(&t) = times_s.iter().find(|t| !t.is_finite()) {
            return Err(PlanError::problem("waypoint time", t, "not finite"));
        }
        if let Some(w) = times_s.windows(2).find(|w| w[1] <= w[0]) {
            return Err(PlanError::problem(
                "waypoint time",
                w[1],
                format!("must be later than the previous one ({})", w[0]),
            ));
        }
        Ok(Self {
            inv_dt: times_s.windows(2).map(|w| 1.0 / (w[1] - w[0])).collect(),
            times_s: times_s.to_vec(),
            points: points.to_vec(),
        })
    }

    /// The waypoint times.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// The waypoints.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Position and derivatives at `t_s` (held constant outside the waypoint times).
    pub fn eval(&self, t_s: f64) -> Kin1 {
        let n = self.times_s.len();
        if t_s <= self.times_s[0] {
            return Kin1 {
                pos: self.points[0],
                ..Kin1::default()
            };
        }
        if t_s >= self.times_s[n - 1] {
            return Kin1 {
                pos: self.points[n - 1],
                ..Kin1::default()
            };
        }
        let i = self.times_s.partition_point(|&ti| ti <= t_s) - 1;
        let (p0, p1) = (self.points[i], self.points[i + 1]);
        let k = self.inv_dt[i];
        let d = p1 - p0;
        let s = (t_s - self.times_s[i]) * k;
        Kin1 {
            pos: p0 + d * s * s * (3.0 - 2.0 * s),
            vel: d * 6.0 * s * (1.0 - s) * k,
            acc: d * (6.0 - 12.0 * s) * k * k,
            jerk: -12.0 * d * k * k * k,
        }
    }

    /// The instant at which the trajectory passes `pos`, for a trajectory whose waypoints
    /// never reverse direction (like [`swing_y`]); a position held over an interval gives
    /// the end of the hold; `None` when it never gets there.
    pub fn time_at(&self, pos: f64) -> Option<f64> {
        self.points
            .windows(2)
            .zip(self.times_s.windows(2))
            .find_map(|(p, t)| {
                let d = p[1] - p[0];
                let u = (pos - p[0]) / d;
                (d != 0.0 && (0.0..=1.0).contains(&u)).then(|| t[0] + (t[1] - t[0]) * smoothstep_inverse(u))
            })
    }

    /// Time from the first to the last waypoint.
    pub fn duration_s(&self) -> f64 {
        self.times_s[self.times_s.len() - 1] - self.times_s[0]
    }
}

/// Inverse of the smoothstep `h(s) = 3s² − 2s³` on `[0, 1]`.
pub fn smoothstep_inverse(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    0.5 - ((1.0 - 2.0 * u).asin() / 3.0).sin()
}

/// The shared forward motion of the swing foot: held at `start_y_m` until
/// `lift_off_delay · duration_s`, then a smoothstep to `goal_y_m` at `duration_s`.
pub fn swing_y(start_y_m: f64, goal_y_m: f64, duration_s: f64, lift_off_delay: f64) -> Result<CubicPolyTraj> {
    crate::params::check_lift_off_delay(lift_off_delay)?;
    if lift_off_delay > 0.0 {
        CubicPolyTraj::new(
            &[start_y_m, start_y_m, goal_y_m],
            &[0.0, lift_off_delay * duration_s, duration_s],
        )
    } else {
        CubicPolyTraj::new(&[start_y_m, goal_y_m], &[0.0, duration_s])
    }
}

/// The state of the swing foot centroid at one instant (robot frame, sagittal plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SwingState {
    /// Time since lift-off (s).
    pub t_s: f64,
    /// Forward position (m).
    pub y_m: f64,
    /// Height above the floor (m).
    pub z_m: f64,
    /// Forward velocity (m/s).
    pub vy_mps: f64,
    /// Vertical velocity (m/s).
    pub vz_mps: f64,
    /// Forward acceleration (m/s²).
    pub ay_mps2: f64,
    /// Vertical acceleration (m/s²).
    pub az_mps2: f64,
    /// Forward jerk (m/s³).
    pub jy_mps3: f64,
    /// Vertical jerk (m/s³).
    pub jz_mps3: f64,
}

/// A continuous swing-foot centroid path over `[0, duration_s]`, as a backend built it.
/// The referees evaluate it wherever they like, not only at the backend's samples.
pub trait SwingCurve: Send + Sync + std::fmt::Debug {
    /// Swing duration (s).
    fn duration_s(&self) -> f64;
    /// The state at `t_s` (clamped to the swing).
    fn state(&self, t_s: f64) -> SwingState;
}

/// The thesis's swing shape: [`swing_y`] forward and a `cubicpolytraj` for the height
/// through `{0, height, 0}` at `{0, duration/mult, duration}`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolySwing {
    /// Forward motion.
    pub y: CubicPolyTraj,
    /// Height.
    pub z: CubicPolyTraj,
}

impl PolySwing {
    /// The thesis's curve for `(mult, height)`; `mult` must put the peak inside the swing
    /// (`mult > 1`).
    pub fn thesis(y: CubicPolyTraj, mult: f64, height_m: f64) -> Result<Self> {
        let duration_s = y.duration_s();
        if !(mult.is_finite() && mult > 1.0) {
            return Err(PlanError::problem(
                "mult",
                mult,
                "must be > 1 so the peak is inside the swing",
            ));
        }
        let z = CubicPolyTraj::new(&[0.0, height_m, 0.0], &[0.0, duration_s / mult, duration_s])?;
        Ok(Self { y, z })
    }
}

impl SwingCurve for PolySwing {
    fn duration_s(&self) -> f64 {
        self.y.duration_s()
    }

    fn state(&self, t_s: f64) -> SwingState {
        let y = self.y.eval(t_s);
        let z = self.z.eval(t_s);
        SwingState {
            t_s,
            y_m: y.pos,
            z_m: z.pos,
            vy_mps: y.vel,
            vz_mps: z.vel,
            ay_mps2: y.acc,
            az_mps2: z.acc,
            jy_mps3: y.jerk,
            jz_mps3: z.jerk,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn cubic_meets_waypoints_with_zero_velocity() {
        let c = CubicPolyTraj::new(&[0.0, 0.3, 0.0], &[0.0, 0.4, 1.0]).unwrap();
        for (t, p) in [(0.0, 0.0), (0.4, 0.3), (1.0, 0.0)] {
            let k = c.eval(t);
            assert!(close(k.pos, p, 1e-15) && close(k.vel, 0.0, 1e-12), "{t}: {k:?}");
        }
        // Held outside.
        assert_eq!(c.eval(-1.0).pos, 0.0);
        assert_eq!(c.eval(2.0).pos, 0.0);
    }

    #[test]
    fn cubic_matches_the_analytic_piece() {
        // Second piece: 0.3 -> 0 over [0.4, 1.0], at s = 0.25.
        let c = CubicPolyTraj::new(&[0.0, 0.3, 0.0], &[0.0, 0.4, 1.0]).unwrap();
        let t = 0.4 + 0.25 * 0.6;
        let k = c.eval(t);
        let d = -0.3;
        let s: f64 = 0.25;
        assert!(close(k.pos, 0.3 + d * (3.0 * s * s - 2.0 * s.powi(3)), 1e-15));
        assert!(close(k.vel, d * (6.0 * s - 6.0 * s * s) / 0.6, 1e-12));
        assert!(close(k.acc, d * (6.0 - 12.0 * s) / 0.36, 1e-12));
        assert!(close(k.jerk, -12.0 * d / 0.216, 1e-9));
    }

    #[test]
    fn derivatives_agree_with_finite_differences() {
        let c = CubicPolyTraj::new(&[0.1, 0.5, -0.2, 0.0], &[0.0, 0.3, 0.7, 1.2]).unwrap();
        let h = 1e-6;
        for i in 1..60 {
            let t = i as f64 * 0.02;
            if c.times_s().iter().any(|&w| (w - t).abs() < 1e-3) {
                continue;
            }
            let (a, b, k) = (c.eval(t - h), c.eval(t + h), c.eval(t));
            assert!(close(k.vel, (b.pos - a.pos) / (2.0 * h), 1e-6), "vel at {t}");
            assert!(close(k.acc, (b.vel - a.vel) / (2.0 * h), 1e-5), "acc at {t}");
            assert!(close(k.jerk, (b.acc - a.acc) / (2.0 * h), 1e-3), "jerk at {t}");
        }
    }

    #[test]
    fn peak_is_exactly_at_the_middle_waypoint() {
        let c = CubicPolyTraj::new(&[0.0, 0.25, 0.0], &[0.0, 0.45, 1.0]).unwrap();
        let max = (0..=10_000)
            .map(|i| c.eval(i as f64 / 10_000.0).pos)
            .fold(f64::MIN, f64::max);
        assert!(close(max, 0.25, 1e-15));
    }

    #[test]
    fn bad_waypoints_are_errors() {
        assert!(CubicPolyTraj::new(&[0.0, 1.0], &[0.0, 0.0]).is_err());
        assert!(CubicPolyTraj::new(&[0.0, 1.0], &[1.0, 0.5]).is_err());
        assert!(CubicPolyTraj::new(&[0.0, f64::NAN], &[0.0, 1.0]).is_err());
        assert!(CubicPolyTraj::new(&[0.0], &[0.0]).is_err());
        assert!(CubicPolyTraj::new(&[0.0, 1.0], &[0.0]).is_err());
    }

    #[test]
    fn swing_y_holds_then_travels() {
        let y = swing_y(-0.11, 0.625, 1.0, 0.3).unwrap();
        assert_eq!(y.eval(0.2).pos, -0.11);
        assert_eq!(y.eval(0.2).vel, 0.0);
        assert!(close(y.eval(0.65).pos, (-0.11 + 0.625) / 2.0, 1e-12));
        assert!(close(y.eval(1.0).pos, 0.625, 1e-15));
        assert!(swing_y(0.0, 1.0, 1.0, 1.0).is_err());
        let plain = swing_y(0.0, 1.0, 1.0, 0.0).unwrap();
        assert!(close(plain.eval(0.5).pos, 0.5, 1e-15));
    }

    #[test]
    fn time_at_inverts_a_monotone_trajectory() {
        let y = swing_y(-0.1, 0.6, 1.0, 0.3).unwrap();
        for i in 0..=50 {
            let want = 0.3 + 0.7 * i as f64 / 50.0;
            let t = y.time_at(y.eval(want).pos).unwrap();
            assert!(close(t, want, 1e-7), "{t} vs {want}");
        }
        assert_eq!(y.time_at(0.7), None);
        assert!(close(y.time_at(-0.1).unwrap(), 0.3, 1e-12));
    }

    #[test]
    fn smoothstep_inverse_inverts() {
        for i in 0..=100 {
            let s = i as f64 / 100.0;
            let u = 3.0 * s * s - 2.0 * s * s * s;
            assert!(close(smoothstep_inverse(u), s, 1e-9), "{s}");
        }
    }

    #[test]
    fn thesis_curve_rejects_a_peak_outside_the_swing() {
        let y = swing_y(0.0, 0.5, 1.0, 0.3).unwrap();
        assert!(PolySwing::thesis(y.clone(), 1.0, 0.2).is_err());
        assert!(PolySwing::thesis(y.clone(), f64::NAN, 0.2).is_err());
        let c = PolySwing::thesis(y, 2.0, 0.2).unwrap();
        assert!(close(c.state(0.5).z_m, 0.2, 1e-15));
    }
}
