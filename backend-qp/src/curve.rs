//! The QP's swing curve: the shared forward motion and a Bezier height.

use planner_api::traj::CubicPolyTraj;
use planner_api::{SwingCurve, SwingState};

use crate::bezier;

/// Largest degree evaluated without allocating.
pub const MAX_DEGREE: usize = 20;

/// y(t) from the shared timing, z(t) a Bezier curve in τ = t / T.
#[derive(Debug, Clone, PartialEq)]
pub struct BezierSwing {
    y: CubicPolyTraj,
    duration_s: f64,
    ctrl: Vec<f64>,
    d1: Vec<f64>,
    d2: Vec<f64>,
    d3: Vec<f64>,
}

impl BezierSwing {
    /// The curve of control points `ctrl` (degree at most [`MAX_DEGREE`]).
    pub fn new(y: CubicPolyTraj, ctrl: Vec<f64>) -> Self {
        let d1 = bezier::derivative(&ctrl);
        let d2 = bezier::derivative(&d1);
        let d3 = bezier::derivative(&d2);
        Self {
            duration_s: y.duration_s(),
            y,
            ctrl,
            d1,
            d2,
            d3,
        }
    }

    /// The control points of z(τ) (m).
    pub fn control_points(&self) -> &[f64] {
        &self.ctrl
    }
}

impl SwingCurve for BezierSwing {
    fn duration_s(&self) -> f64 {
        self.duration_s
    }

    fn state(&self, t_s: f64) -> SwingState {
        let t = t_s.clamp(0.0, self.duration_s);
        let tau = t / self.duration_s;
        let k = 1.0 / self.duration_s;
        let y = self.y.eval(t);
        SwingState {
            t_s,
            y_m: y.pos,
            z_m: bezier::eval(&self.ctrl, tau),
            vy_mps: y.vel,
            vz_mps: bezier::eval(&self.d1, tau) * k,
            ay_mps2: y.acc,
            az_mps2: bezier::eval(&self.d2, tau) * k * k,
            jy_mps3: y.jerk,
            jz_mps3: bezier::eval(&self.d3, tau) * k * k * k,
        }
    }
}
