//! Metrics of a swing curve, measured the same way for every backend and study.

use crate::SwingCurve;

/// The rank among `n` sorted values (0-based) at which every quantile exoplan reports is
/// taken: `round((n − 1)·q)`, the nearest value, no interpolation (0 for `n` = 0).
pub fn quantile_rank(n: usize, q: f64) -> usize {
    ((n.saturating_sub(1)) as f64 * q.clamp(0.0, 1.0)).round() as usize
}

/// The `q`-quantile of `values` at [`quantile_rank`] (sorted by total order); `None` when
/// there are none.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.get(quantile_rank(sorted.len(), q)).copied()
}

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

    /// The rank rounds to the nearest value: the median of an even count is the upper
    /// middle one, the extremes are the extremes.
    #[test]
    fn quantiles_are_taken_at_the_rounded_rank() {
        let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), Some(51.0));
        assert_eq!(quantile(&v, 0.95), Some(95.0));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(100.0));
        assert_eq!(quantile(&[2.0], 0.95), Some(2.0));
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile_rank(7, 0.98), 6);
        assert_eq!(quantile_rank(130, 0.98), 126);
    }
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
