//! The (mult, height) cost shared by every search method.

use planner_api::traj::{CubicPolyTraj, PolySwing};
use planner_api::{Result, SwingProblem};

/// One candidate's evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Eval {
    /// It breaks a limit (height above the max or not positive, peak outside the swing).
    Rejected,
    /// Its clearance above f2 (m), `+∞` when the path never passes over f2.
    Scored {
        /// Minimum of `z − f2(y)` over the path.
        clearance_m: f64,
    },
}

/// Evaluates thesis-shaped swings `(mult, height)` of one problem exactly.
///
/// The height of a `cubicpolytraj` through `{0, h, 0}` rises, then falls, so over any
/// time interval its minimum is at an end. For each run of equal f2 the path crosses,
/// the interval's ends are the instants y(t) enters and leaves it (closed-form inverse of
/// the smoothstep), so the clearance is exact from two evaluations per run, and agrees
/// with the dense referee.
#[derive(Debug, Clone)]
pub struct SwingCost {
    y: CubicPolyTraj,
    /// `(t_enter, t_leave, f2)` per run of f2 on the path.
    windows: Vec<(f64, f64, f64)>,
    duration_s: f64,
    max_height_m: f64,
    margin_m: f64,
    penalty_weight: f64,
}

impl SwingCost {
    /// Precomputes the problem's crossing windows.
    pub fn new(problem: &SwingProblem, margin_m: f64, penalty_weight: f64) -> Result<Self> {
        let y = problem.y_trajectory()?;
        let (a, b) = (problem.start_y_m(), problem.goal_y_m());
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let windows = problem
            .enlarged()
            .runs()
            .into_iter()
            .filter(|&(r_lo, r_hi, _)| r_hi > lo && r_lo <= hi)
            .filter_map(|(r_lo, r_hi, f2)| {
                let (t0, t1) = (y.time_at(r_lo.max(lo))?, y.time_at(r_hi.min(hi))?);
                Some((t0.min(t1), t0.max(t1), f2))
            })
            .collect();
        Ok(Self {
            duration_s: problem.timing().duration_s,
            max_height_m: problem.max_step_height_m(),
            y,
            windows,
            margin_m,
            penalty_weight,
        })
    }

    /// True when the path passes over no enlarged obstacle.
    pub fn is_free(&self) -> bool {
        self.windows.is_empty()
    }

    /// The required clearance (m).
    pub fn margin_m(&self) -> f64 {
        self.margin_m
    }

    /// The candidate's curve.
    pub fn curve(&self, mult: f64, height_m: f64) -> Result<PolySwing> {
        PolySwing::thesis(self.y.clone(), mult, height_m)
    }

    /// Evaluates a candidate.
    pub fn evaluate(&self, mult: f64, height_m: f64) -> Eval {
        if !(mult.is_finite() && mult > 1.0 && height_m.is_finite())
            || height_m <= 0.0
            || height_m > self.max_height_m
        {
            return Eval::Rejected;
        }
        let t_peak = self.duration_s / mult;
        let z = |t: f64| {
            let (t0, t1, from, to) = if t <= t_peak {
                (0.0, t_peak, 0.0, height_m)
            } else {
                (t_peak, self.duration_s, height_m, 0.0)
            };
            let s = (t - t0) / (t1 - t0);
            from + (to - from) * s * s * (3.0 - 2.0 * s)
        };
        let clearance_m = self
            .windows
            .iter()
            .map(|&(t0, t1, f2)| z(t0).min(z(t1)) - f2)
            .fold(f64::INFINITY, f64::min);
        Eval::Scored { clearance_m }
    }

    /// The variants' penalised cost: the peak height plus `penalty_weight` times the
    /// shortfall of clearance below the margin; a rejected candidate costs more than any
    /// valid one, growing with its distance from the limits so a simplex walks back.
    pub fn penalised(&self, mult: f64, height_m: f64, slack_m: f64) -> f64 {
        match self.evaluate(mult, height_m) {
            Eval::Scored { clearance_m } => {
                height_m + self.penalty_weight * (self.margin_m + slack_m - clearance_m).max(0.0)
            }
            Eval::Rejected => {
                let off =
                    (1.0 - mult).max(0.0) + (height_m - self.max_height_m).max(0.0) + (-height_m).max(0.0);
                let off = if off.is_finite() { off } else { 1e6 };
                1e3 * (1.0 + off)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_api::testing::thesis_experiments;
    use planner_api::{ExoParams, referee};

    #[test]
    fn exact_clearance_agrees_with_the_dense_referee() {
        let params = planner_api::Checked::<ExoParams>::default();
        for e in thesis_experiments() {
            let problem = e.problem(&params);
            let cost = SwingCost::new(&problem, 0.0, 10.0).unwrap();
            for (mult, h) in [(2.0, 0.3), (1.5, 0.38), (2.6, 0.25), (1.9, 0.34)] {
                let Eval::Scored { clearance_m } = cost.evaluate(mult, h) else {
                    panic!()
                };
                let dense = referee::judge(&cost.curve(mult, h).unwrap(), &problem).min_clearance_m;
                match dense {
                    None => assert!(clearance_m.is_infinite(), "{}", e.name),
                    Some(d) => assert!(
                        (d - clearance_m).abs() < 1e-9,
                        "{} {mult} {h}: {d} vs {clearance_m}",
                        e.name
                    ),
                }
            }
        }
    }

    #[test]
    fn limits_reject() {
        let params = planner_api::Checked::<ExoParams>::default();
        let problem = thesis_experiments()[0].problem(&params);
        let cost = SwingCost::new(&problem, 0.0, 10.0).unwrap();
        assert_eq!(cost.evaluate(1.0, 0.3), Eval::Rejected);
        assert_eq!(cost.evaluate(2.0, 0.41), Eval::Rejected);
        assert_eq!(cost.evaluate(2.0, -0.01), Eval::Rejected);
        assert_eq!(cost.evaluate(f64::NAN, 0.3), Eval::Rejected);
        assert!(cost.penalised(2.0, 0.5, 0.0) > 1e3);
        assert!(cost.penalised(2.0, 0.39, 0.0) < 1e2);
    }
}
