use planner_api::SwingCurve;
use planner_api::traj::{CubicPolyTraj, PolySwing};

use super::*;
use crate::curve::BezierSwing;
use planner_api::Validate;

/// The swing's duration (s): not 1, so that τ = t / T is tested.
const T: f64 = 1.3;

fn unit_y() -> CubicPolyTraj {
    planner_api::traj::swing_y(0.0, 0.5, T, 0.0).unwrap_or_else(|e| panic!("{e}"))
}

/// z and its τ-derivatives at τ.
fn at(curve: &BezierSwing, tau: f64) -> (f64, f64, f64, f64) {
    let s = curve.state(tau * T);
    (s.z_m, s.vz_mps * T, s.az_mps2 * T * T, s.jz_mps3 * T * T * T)
}

fn curve(basis: &Basis, x: &[f64]) -> BezierSwing {
    BezierSwing::piecewise(unit_y(), basis.breaks(), basis.control_points(x))
}

fn quadratic(basis: &Basis, x: &[f64]) -> f64 {
    let h = basis.hessian();
    (0..x.len())
        .flat_map(|i| (0..x.len()).map(move |j| (i, j)))
        .map(|(i, j)| x[i] * h[i][j] * x[j])
        .sum()
}

/// ∫₀¹ (d^r z/dτ^r)² dτ by a midpoint sum over the curve.
fn integral(curve: &BezierSwing, order: usize) -> f64 {
    let n = 200_000;
    (0..n)
        .map(|k| {
            let (_, _, acc, jerk) = at(curve, (k as f64 + 0.5) / n as f64);
            match order {
                2 => acc,
                _ => jerk,
            }
            .powi(2)
        })
        .sum::<f64>()
        / n as f64
}

fn cubic(waypoints: usize, velocities: Velocities, objective: Objective) -> Config {
    Config {
        shape: Shape::Cubic,
        waypoints,
        velocities,
        objective,
        ..Config::default()
    }
}

fn some_x(basis: &Basis) -> Vec<f64> {
    (0..basis.vars())
        .map(|i| 0.1 + 0.03 * i as f64 - 0.01 * (i % 3) as f64)
        .collect()
}

#[test]
fn hessian_is_the_integral_of_the_squared_derivative() {
    let bezier = Config {
        shape: Shape::Bezier,
        ..Config::default()
    };
    let configs = [
        bezier.clone(),
        Config {
            objective: Objective::Jerk,
            zero_end_acceleration: true,
            ..bezier
        },
        Config::default(),
        cubic(1, Velocities::Zero, Objective::Acceleration),
        cubic(3, Velocities::Free, Objective::Acceleration),
        Config {
            waypoint_fractions: vec![0.2, 0.7],
            ..cubic(2, Velocities::Free, Objective::Jerk)
        },
    ];
    for config in configs {
        config.validate().unwrap();
        let basis = Basis::new(&config);
        let x = some_x(&basis);
        let (quad, sum) = (quadratic(&basis, &x), integral(&curve(&basis, &x), basis.order()));
        assert!(
            (quad - sum).abs() < 1e-5 * sum,
            "{}: {quad} vs {sum}",
            basis.describe()
        );
    }
}

#[test]
fn one_waypoint_with_zero_velocities_is_the_thesis_curve() {
    for fraction in [0.5, 0.3, 1.0 / 1.7] {
        let config = Config {
            waypoint_fractions: vec![fraction],
            ..cubic(1, Velocities::Zero, Objective::Acceleration)
        };
        let basis = Basis::new(&config);
        assert_eq!(basis.vars(), 1);
        let height = 0.23;
        let ours = curve(&basis, &[height]);
        let thesis = PolySwing::thesis(unit_y(), 1.0 / fraction, height).unwrap();
        // Inside the swing: at its ends cubicpolytraj holds (zero acceleration outside).
        assert!((ours.duration_s() - T).abs() < 1e-15);
        for k in 1..1000 {
            let t = T * k as f64 / 1000.0;
            let (a, b) = (ours.state(t), thesis.state(t));
            for (x, y) in [(a.z_m, b.z_m), (a.vz_mps, b.vz_mps), (a.az_mps2, b.az_mps2)] {
                assert!((x - y).abs() < 1e-9, "τ = {t}: {x} vs {y}");
            }
        }
    }
}

#[test]
fn zero_velocity_waypoints_are_cubicpolytraj() {
    let config = cubic(3, Velocities::Zero, Objective::Acceleration);
    let basis = Basis::new(&config);
    let heights = [0.1, 0.3, 0.2];
    let ours = curve(&basis, &heights);
    let times = [0.0, 0.25, 0.5, 0.75, 1.0].map(|f| f * T);
    let matlab = CubicPolyTraj::new(&[0.0, 0.1, 0.3, 0.2, 0.0], &times).unwrap();
    for k in 0..=400 {
        let t = T * k as f64 / 400.0;
        assert!((ours.state(t).z_m - matlab.eval(t).pos).abs() < 1e-12, "{t}");
    }
    assert_eq!(ours.breaks(), [0.0, 0.25, 0.5, 0.75, 1.0]);
    assert_eq!(ours.pieces().count(), 4);
}

#[test]
fn free_velocities_are_the_slopes_at_the_waypoints_and_the_ends_rest() {
    let config = cubic(2, Velocities::Free, Objective::Acceleration);
    let basis = Basis::new(&config);
    let x = [0.2, 0.25, 0.4, -0.3];
    let c = curve(&basis, &x);
    for (k, tau) in [(0, 1.0 / 3.0), (1, 2.0 / 3.0)] {
        let (z, v, _, _) = at(&c, tau);
        assert!((z - x[k]).abs() < 1e-12);
        assert!((v - x[2 + k]).abs() < 1e-9, "{v} vs {}", x[2 + k]);
    }
    for tau in [0.0, 1.0] {
        let (z, v, _, _) = at(&c, tau);
        assert!(z.abs() < 1e-15 && v.abs() < 1e-12);
    }
}

#[test]
fn spline_equalities_measure_the_acceleration_jump() {
    let config = Config {
        waypoint_fractions: vec![0.3, 0.55, 0.8],
        ..cubic(3, Velocities::Spline, Objective::Acceleration)
    };
    let basis = Basis::new(&config);
    assert_eq!(basis.equalities().len(), 3);
    let x = some_x(&basis);
    let c = curve(&basis, &x);
    for (row, tau) in basis.equalities().iter().zip([0.3, 0.55, 0.8]) {
        let eps = 1e-9;
        let jump = at(&c, tau - eps).2 - at(&c, tau + eps).2;
        let value: f64 = row.iter().zip(&x).map(|(r, v)| r * v).sum();
        // The row is the jump divided by 6.
        assert!(
            (6.0 * value - jump).abs() < 1e-5 * jump.abs().max(1.0),
            "{value} vs {jump}"
        );
        assert!(jump.abs() > 1e-3, "the test's x must have a jump");
    }
    assert!(
        cubic(3, Velocities::Free, Objective::Acceleration)
            .validate()
            .is_ok()
    );
    assert!(
        Basis::new(&cubic(3, Velocities::Free, Objective::Acceleration))
            .equalities()
            .is_empty()
    );
}

#[test]
fn restricted_rows_and_value_rows_reproduce_the_curve() {
    let config = cubic(2, Velocities::Free, Objective::Acceleration);
    let basis = Basis::new(&config);
    let x = some_x(&basis);
    let c = curve(&basis, &x);
    for (a, b) in [(0.05, 0.2), (0.34, 0.6), (0.7, 1.0)] {
        let sub: Vec<f64> = basis.restricted_rows(a, b).iter().map(|r| dot(r, &x)).collect();
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let want = at(&c, a + (b - a) * s).0;
            assert!((bezier::eval(&sub, s) - want).abs() < 1e-12, "[{a}, {b}] at {s}");
        }
    }
    for tau in [0.0, 0.2, 0.5, 0.9, 1.0] {
        assert!(
            (dot(&basis.value_row(tau), &x) - at(&c, tau).0).abs() < 1e-12,
            "{tau}"
        );
    }
}

#[test]
fn the_bezier_is_one_piece_of_its_free_control_points() {
    let config = Config {
        shape: Shape::Bezier,
        degree: 8,
        ..Config::default()
    };
    let basis = Basis::new(&config);
    assert_eq!(basis.breaks(), [0.0, 1.0]);
    assert!(
        basis.describe().contains("degree-8 Bezier"),
        "{}",
        basis.describe()
    );
    // Control points 2..=6 free, the ends pinned: z = ż = 0 at both ends.
    let x = [0.1, 0.2, 0.3, 0.4, 0.5];
    assert_eq!(
        basis.control_points(&x),
        [vec![0.0, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.0, 0.0]]
    );
}

#[test]
fn a_curve_without_pieces_has_no_height_and_does_not_panic() {
    let c = BezierSwing::piecewise(unit_y(), vec![0.0, 1.0], Vec::new());
    let s = c.state(0.5 * T);
    assert_eq!((s.z_m, s.vz_mps), (0.0, 0.0));
    assert!(s.y_m > 0.0 && s.y_m < 0.5);
}
