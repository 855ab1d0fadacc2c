//! Metrics of a swing curve, measured the same way for every backend and study.

use crate::SwingCurve;

/// Intervals of the integrals (midpoint rule: never on a waypoint, where the
/// acceleration of a `cubicpolytraj` jumps).
const INTEGRAL_STEPS: usize = 2000;

/// `(∫(ÿ² + z̈²) dt, ∫(y⃛² + z⃛²) dt, path length)` of the foot centroid.
pub fn curve_integrals(curve: &dyn SwingCurve) -> (f64, f64, f64) {
    let dt = curve.duration_s() / INTEGRAL_STEPS as f64;
    let (mut acc, mut jerk, mut length) = (0.0, 0.0, 0.0);
    let mut prev = curve.state(0.0);
    for i in 0..INTEGRAL_STEPS {
        let m = curve.state((i as f64 + 0.5) * dt);
        acc += (m.ay_mps2.powi(2) + m.az_mps2.powi(2)) * dt;
        jerk += (m.jy_mps3.powi(2) + m.jz_mps3.powi(2)) * dt;
        let s = curve.state((i + 1) as f64 * dt);
        length += (s.y_m - prev.y_m).hypot(s.z_m - prev.z_m);
        prev = s;
    }
    (acc, jerk, length)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traj::{CubicPolyTraj, PolySwing};

    /// A cubic piece `p0 + d(3s² − 2s³)` over Δ has ∫ p̈² dt = 12 d²/Δ³ and
    /// ∫ p⃛² dt = 144 d²/Δ⁵.
    #[test]
    fn integrals_of_hand_computed_cubics() {
        let y = CubicPolyTraj::new(&[0.0, 0.5], &[0.0, 1.0]).unwrap();
        let c = PolySwing::thesis(y, 2.0, 0.2).unwrap();
        let (acc, jerk, length) = curve_integrals(&c);
        // y: d = 0.5 over 1 s; z: d = ±0.2 over two halves of 0.5 s.
        let want_acc = 12.0 * 0.25 + 2.0 * 12.0 * 0.04 / 0.125;
        let want_jerk = 144.0 * 0.25 + 2.0 * 144.0 * 0.04 / 0.03125;
        assert!((acc - want_acc).abs() < 1e-3 * want_acc, "{acc} vs {want_acc}");
        assert!(
            (jerk - want_jerk).abs() < 1e-3 * want_jerk,
            "{jerk} vs {want_jerk}"
        );
        // Longer than the chord, shorter than up-over-down.
        assert!(length > (0.5f64).hypot(0.0) && length < 0.5 + 0.4, "{length}");
    }

    #[test]
    fn a_straight_slide_has_its_length_and_no_vertical_terms() {
        let y = CubicPolyTraj::new(&[0.0, 0.3], &[0.0, 1.0]).unwrap();
        let c = PolySwing {
            y,
            z: CubicPolyTraj::new(&[0.0, 0.0], &[0.0, 1.0]).unwrap(),
        };
        let (acc, _, length) = curve_integrals(&c);
        assert!((length - 0.3).abs() < 1e-9);
        assert!((acc - 12.0 * 0.09).abs() < 1e-3);
    }
}
