//! The QP: variables, constraints, objective, and the call to Clarabel.
//!
//! Variables: the free control points `x` of z(τ) (the first and last two are pinned
//! to 0 for z = ż = 0 at lift-off and touch-down, three with z̈ = 0) and an epigraph
//! variable `p` for the peak. Constraints, all `A·[x; p] ≤ b`:
//! - clearance: on every sub-interval of τ whose y range meets f2, every control point
//!   of the restricted curve (de Casteljau) lies above the highest f2 there; by the
//!   convex-hull property the whole sub-curve does;
//! - floor and peak: on each of `bound_subintervals` restrictions, every control point
//!   lies in `[0, p]`, `p <= max step height`, so 0 <= z <= max over the whole swing
//!   (the hull of the whole curve's control polygon would be far too loose);
//! - lift: z(½) >= `min_mid_swing_height_m`.
//!
//! Objective: `T^(1−2r)·cᵀ D_rᵀ G D_r c + w·p`, the integral of the squared r-th time
//! derivative (r = 2 acceleration, 3 jerk; G the Bernstein Gram matrix) plus the peak.
//! Constraints are tightened by [`SLACK_M`] so that an interior-point solution within its
//! tolerance still satisfies them exactly.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use planner_api::{PlanError, SwingProblem};

use crate::bezier;
use crate::config::{Config, Objective};

/// Tightening of every inequality (m): beyond Clarabel's feasibility tolerance.
pub const SLACK_M: f64 = 1e-6;

/// What depends only on the settings: free indices and the objective's quadratic form.
#[derive(Debug, Clone)]
pub struct Shape {
    degree: usize,
    free: Vec<usize>,
    /// `Sᵀ D_rᵀ G D_r S` over the free control points (unscaled by T).
    hessian: Vec<Vec<f64>>,
    order: usize,
}

impl Shape {
    /// Builds the shape for `config` (validated).
    pub fn new(config: &Config) -> Self {
        let degree = config.degree;
        let pinned = if config.zero_end_acceleration { 3 } else { 2 };
        let free: Vec<usize> = (pinned..=degree - pinned).collect();
        let order = match config.objective {
            Objective::Acceleration => 2,
            Objective::Jerk => 3,
        };
        let d = bezier::derivative_matrix(degree, order);
        let g = bezier::gram(degree - order);
        let hessian = free
            .iter()
            .map(|&i| {
                free.iter()
                    .map(|&j| {
                        let mut s = 0.0;
                        for (a, ga) in g.iter().enumerate() {
                            for (b, gab) in ga.iter().enumerate() {
                                s += d[a][i] * gab * d[b][j];
                            }
                        }
                        s
                    })
                    .collect()
            })
            .collect();
        Self {
            degree,
            free,
            hessian,
            order,
        }
    }

    /// The full control points from the free ones.
    pub fn control_points(&self, x: &[f64]) -> Vec<f64> {
        let mut c = vec![0.0; self.degree + 1];
        for (&i, &v) in self.free.iter().zip(x) {
            c[i] = v;
        }
        c
    }
}

/// One solved QP.
#[derive(Debug, Clone)]
pub struct Solved {
    /// Control points of z(τ).
    pub ctrl: Vec<f64>,
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Objective value.
    pub objective: f64,
    /// Clarabel's iterations.
    pub iterations: u32,
    /// Constraint rows.
    pub rows: usize,
    /// Sub-intervals with a clearance certificate.
    pub certified_intervals: usize,
}

/// Sub-intervals `(a, b, f2_max)` of τ whose y range meets f2, refined at f2's edges.
fn clearance_intervals(problem: &SwingProblem, config: &Config) -> Result<Vec<(f64, f64, f64)>, PlanError> {
    let y = problem.y_trajectory()?;
    let f2 = problem.enlarged();
    let duration = problem.timing().duration_s;
    let mut out = Vec::new();
    let mut stack: Vec<(f64, f64, u32)> = (0..config.subintervals)
        .rev()
        .map(|k| {
            let n = config.subintervals as f64;
            (k as f64 / n, (k + 1) as f64 / n, 0)
        })
        .collect();
    while let Some((a, b, depth)) = stack.pop() {
        let (ya, yb) = (y.eval(a * duration).pos, y.eval(b * duration).pos);
        let Some(h) = f2.max_height_between(ya, yb) else {
            continue;
        };
        let uniform = f2.height_at(ya) == Some(h) && f2.height_at(yb) == Some(h);
        if !uniform && depth < config.edge_refinements {
            let mid = 0.5 * (a + b);
            stack.push((mid, b, depth + 1));
            stack.push((a, mid, depth + 1));
        } else {
            out.push((a, b, h));
        }
    }
    Ok(out)
}

/// The union of sub-intervals `(a, b, _)` (sorted by a) as disjoint `(a, b)`.
fn merged(intervals: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = intervals.iter().map(|&(a, b, _)| (a, b)).collect();
    sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (a, b) in sorted {
        match out.last_mut() {
            Some(last) if a <= last.1 + 1e-12 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// Column-major CSC from dense rows.
fn csc(rows: &[Vec<f64>], ncols: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(ncols + 1);
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    colptr.push(0);
    for j in 0..ncols {
        for (i, row) in rows.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), ncols, colptr, rowval, nzval)
}

/// Builds and solves the QP of `problem` (whose timing carries the delay to use).
pub fn solve(shape: &Shape, config: &Config, problem: &SwingProblem) -> Result<Solved, PlanError> {
    let intervals = clearance_intervals(problem, config)?;
    let m = shape.free.len();
    let n = m + 1;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for &(a, b, h) in &intervals {
        let restricted = bezier::restriction_matrix(shape.degree, a, b);
        let need = h + config.clearance_margin_m + SLACK_M;
        for (j, r) in restricted.iter().enumerate() {
            // The first point of a sub-curve is the last of its left neighbour.
            if j == 0 && prev.is_some_and(|(pb, ph)| (pb - a).abs() < 1e-12 && ph >= h) {
                continue;
            }
            let mut row: Vec<f64> = shape.free.iter().map(|&i| -r[i]).collect();
            row.push(0.0);
            rows.push(row);
            rhs.push(-need);
        }
        prev = Some((b, h));
    }
    // Floor and peak, certified on the hulls of `bound_subintervals` restrictions; the
    // floor rows are redundant where clearance rows already hold the curve up.
    let covered = merged(&intervals);
    let kb = config.bound_subintervals;
    for k in 0..kb {
        let (a, b) = (k as f64 / kb as f64, (k + 1) as f64 / kb as f64);
        let floor_needed = !covered.iter().any(|&(lo, hi)| lo <= a + 1e-12 && hi >= b - 1e-12);
        let restricted = bezier::restriction_matrix(shape.degree, a, b);
        for (j, r) in restricted.iter().enumerate() {
            if j == 0 && k > 0 {
                continue;
            }
            let coef: Vec<f64> = shape.free.iter().map(|&i| r[i]).collect();
            if coef.iter().all(|&v| v == 0.0) {
                continue;
            }
            if floor_needed {
                let mut floor: Vec<f64> = coef.iter().map(|v| -v).collect();
                floor.push(0.0);
                rows.push(floor);
                rhs.push(-SLACK_M);
            }
            let mut peak = coef;
            peak.push(-1.0);
            rows.push(peak);
            rhs.push(0.0);
        }
    }
    // Lift at mid-swing: z(½) = Σ c_i B_i(½).
    let mut lift: Vec<f64> = shape
        .free
        .iter()
        .map(|&i| -bezier::binom(shape.degree, i) * 0.5f64.powi(shape.degree as i32))
        .collect();
    lift.push(0.0);
    rows.push(lift);
    rhs.push(-config.min_mid_swing_height_m);
    let mut cap = vec![0.0; n];
    cap[m] = 1.0;
    rows.push(cap);
    rhs.push(problem.max_step_height_m() - SLACK_M);

    let duration = problem.timing().duration_s;
    let scale = 2.0 * duration.powi(1 - 2 * shape.order as i32);
    let p_rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i < m && j < m && i <= j {
                        scale * shape.hessian[i][j]
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let p = csc(&p_rows, n);
    let mut q = vec![0.0; n];
    q[m] = config.peak_weight;
    let a = csc(&rows, n);
    let cones = [SupportedConeT::NonnegativeConeT(rows.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .iterative_refinement_enable(config.iterative_refinement)
        .max_iter(config.max_iterations)
        .direct_solve_method(config.linear_solver.clarabel_name().to_owned())
        .build()
        .map_err(|e| failed(format!("settings: {e}")))?;
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &rhs, &cones, settings).map_err(|e| failed(format!("setup: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    Ok(Solved {
        ctrl: shape.control_points(&sol.x[..m]),
        status: sol.status,
        objective: sol.obj_val,
        iterations: sol.iterations,
        rows: rows.len(),
        certified_intervals: intervals.len(),
    })
}

fn failed(status: String) -> PlanError {
    PlanError::SolverFailed {
        solver: "clarabel".to_owned(),
        status,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bezier::eval;

    #[test]
    fn hessian_is_the_integral_of_the_squared_derivative() {
        let config = Config::default();
        let shape = Shape::new(&config);
        let x: Vec<f64> = (0..shape.free.len()).map(|i| 0.1 + 0.03 * i as f64).collect();
        let c = shape.control_points(&x);
        let quad: f64 = (0..x.len())
            .flat_map(|i| (0..x.len()).map(move |j| (i, j)))
            .map(|(i, j)| x[i] * shape.hessian[i][j] * x[j])
            .sum();
        let d2 = bezier::derivative(&bezier::derivative(&c));
        let n = 100_000;
        let sum: f64 = (0..n)
            .map(|k| eval(&d2, (k as f64 + 0.5) / n as f64).powi(2))
            .sum::<f64>()
            / n as f64;
        assert!((quad - sum).abs() < 1e-6 * sum, "{quad} vs {sum}");
    }
}
