//! The QP's swing curve: the shared forward motion and a height made of Bezier pieces.

use planner_api::traj::CubicPolyTraj;
use planner_api::{SwingCurve, SwingState};

use crate::bezier;

/// Largest degree evaluated without allocating.
pub const MAX_DEGREE: usize = 20;

/// One piece of z with its derivatives' control points (per unit of its own parameter).
#[derive(Debug, Clone, PartialEq)]
struct Piece {
    ctrl: Vec<f64>,
    d1: Vec<f64>,
    d2: Vec<f64>,
    d3: Vec<f64>,
}

/// y(t) from the shared timing; z(t) Bezier pieces in τ = t / T, piece k a Bezier curve in
/// `s = (τ − breaks[k]) / (breaks[k+1] − breaks[k])`.
#[derive(Debug, Clone, PartialEq)]
pub struct BezierSwing {
    y: CubicPolyTraj,
    duration_s: f64,
    breaks: Vec<f64>,
    pieces: Vec<Piece>,
}

impl BezierSwing {
    /// One Bezier curve of control points `ctrl` (degree at most [`MAX_DEGREE`]).
    pub fn new(y: CubicPolyTraj, ctrl: Vec<f64>) -> Self {
        Self::piecewise(y, vec![0.0, 1.0], vec![ctrl])
    }

    /// Pieces `pieces[k]` over `[breaks[k], breaks[k+1]]` in τ (`breaks` from 0 to 1,
    /// one more than the pieces, strictly increasing; the pieces meet continuously).
    pub fn piecewise(y: CubicPolyTraj, breaks: Vec<f64>, pieces: Vec<Vec<f64>>) -> Self {
        let pieces = pieces
            .into_iter()
            .map(|ctrl| {
                let d1 = bezier::derivative(&ctrl);
                let d2 = bezier::derivative(&d1);
                let d3 = bezier::derivative(&d2);
                Piece { ctrl, d1, d2, d3 }
            })
            .collect();
        Self {
            duration_s: y.duration_s(),
            y,
            breaks,
            pieces,
        }
    }

    /// The control points of each piece of z (m).
    pub fn pieces(&self) -> impl Iterator<Item = &[f64]> {
        self.pieces.iter().map(|p| p.ctrl.as_slice())
    }

    /// The pieces' boundaries in τ.
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }
}

impl SwingCurve for BezierSwing {
    fn duration_s(&self) -> f64 {
        self.duration_s
    }

    fn state(&self, t_s: f64) -> SwingState {
        let t = t_s.clamp(0.0, self.duration_s);
        let tau = t / self.duration_s;
        let k = self
            .breaks
            .partition_point(|&b| b <= tau)
            .saturating_sub(1)
            .min(self.pieces.len().saturating_sub(1));
        let y = self.y.eval(t);
        // No pieces (or breaks short of them): the height is 0, the forward motion stands.
        let (Some(piece), Some(&start), Some(&end)) =
            (self.pieces.get(k), self.breaks.get(k), self.breaks.get(k + 1))
        else {
            return SwingState {
                t_s,
                y_m: y.pos,
                vy_mps: y.vel,
                ay_mps2: y.acc,
                jy_mps3: y.jerk,
                ..SwingState::default()
            };
        };
        let s = ((tau - start) / (end - start)).clamp(0.0, 1.0);
        // d/dt = 1 / (T · L) · d/ds.
        let rate = 1.0 / (self.duration_s * (end - start));
        SwingState {
            t_s,
            y_m: y.pos,
            z_m: bezier::eval(&piece.ctrl, s),
            vy_mps: y.vel,
            vz_mps: bezier::eval(&piece.d1, s) * rate,
            ay_mps2: y.acc,
            az_mps2: bezier::eval(&piece.d2, s) * rate * rate,
            jy_mps3: y.jerk,
            jz_mps3: bezier::eval(&piece.d3, s) * rate * rate * rate,
        }
    }
}
