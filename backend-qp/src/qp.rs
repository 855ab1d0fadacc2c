//! The QP: variables, constraints, objective, and the call to Clarabel.
//!
//! Variables: those of the height curve's [`Basis`] `x` (a Bezier's free control points,
//! or a cubic's waypoint heights and velocities) and an epigraph variable `p` for the
//! peak. Constraints, all `A·[x; p] ≤ b` (and the basis's equalities `= 0`); every
//! sub-interval below lies inside one piece of the curve:
//! - clearance: on every sub-interval of τ whose y range meets f2, every control point
//!   of the restricted curve (de Casteljau) lies above the highest f2 there; by the
//!   convex-hull property the whole sub-curve does;
//! - floor and peak: on each of `bound_subintervals` restrictions, every control point
//!   lies in `[0, p]`, `p <= max step height`, so 0 <= z <= max over the whole swing
//!   (the hull of the whole curve's control polygon would be far too loose);
//! - lift: z(½) >= `min_mid_swing_height_m`.
//!
//! Objective: `T^(1−2r)·xᵀ H x + w·p`, the integral of the squared r-th time derivative
//! (r = 2 acceleration, 3 jerk; H from the Bernstein Gram matrix, see [`Basis`]) plus the
//! peak.
//! Constraints are tightened by [`SLACK_M`] so that an interior-point solution within its
//! tolerance still satisfies them exactly.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use planner_api::{PlanError, SwingProblem};

use crate::basis::Basis;
use crate::config::Config;

/// Tightening of every inequality (m): beyond Clarabel's feasibility tolerance.
pub const SLACK_M: f64 = 1e-6;

/// One solved QP.
#[derive(Debug, Clone)]
pub struct Solved {
    /// Control points of each piece of z(τ).
    pub pieces: Vec<Vec<f64>>,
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
fn clearance_intervals(
    problem: &SwingProblem,
    config: &Config,
    breaks: &[f64],
) -> Result<Vec<(f64, f64, f64)>, PlanError> {
    let y = problem.y_trajectory()?;
    let f2 = problem.enlarged();
    let duration = problem.timing().duration_s;
    let mut out = Vec::new();
    let mut stack: Vec<(f64, f64, u32)> = uniform_split(config.subintervals, breaks)
        .into_iter()
        .rev()
        .map(|(a, b)| (a, b, 0))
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

/// `[0, 1]` cut into `n` equal parts and at every break: sub-intervals in order, each
/// inside one piece.
fn uniform_split(n: usize, breaks: &[f64]) -> Vec<(f64, f64)> {
    let mut cuts: Vec<f64> = (0..=n)
        .map(|k| k as f64 / n as f64)
        .chain(breaks.iter().copied())
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|b, a| (*b - *a).abs() < 1e-9);
    cuts.windows(2).map(|w| (w[0], w[1])).collect()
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
pub fn solve(basis: &Basis, config: &Config, problem: &SwingProblem) -> Result<Solved, PlanError> {
    let breaks = basis.breaks();
    let intervals = clearance_intervals(problem, config, &breaks)?;
    let m = basis.vars();
    let n = m + 1;
    let with_p = |mut row: Vec<f64>, p: f64| {
        row.push(p);
        row
    };
    let negated = |row: &[f64]| row.iter().map(|v| -v).collect::<Vec<f64>>();
    // Equalities first: Clarabel's zero cone, then the inequalities' nonnegative cone.
    let mut rows: Vec<Vec<f64>> = basis
        .equalities()
        .iter()
        .map(|e| with_p(e.clone(), 0.0))
        .collect();
    let mut rhs: Vec<f64> = vec![0.0; rows.len()];
    let equalities = rows.len();
    let mut prev: Option<(f64, f64)> = None;
    for &(a, b, h) in &intervals {
        let need = h + config.clearance_margin_m + SLACK_M;
        for (j, r) in basis.restricted_rows(a, b).iter().enumerate() {
            // The first point of a sub-curve is the last of its left neighbour.
            if j == 0 && prev.is_some_and(|(pb, ph)| (pb - a).abs() < 1e-12 && ph >= h) {
                continue;
            }
            rows.push(with_p(negated(r), 0.0));
            rhs.push(-need);
        }
        prev = Some((b, h));
    }
    // Floor and peak, certified on the hulls of `bound_subintervals` restrictions; the
    // floor rows are redundant where clearance rows already hold the curve up.
    let covered = merged(&intervals);
    for (k, (a, b)) in uniform_split(config.bound_subintervals, &breaks)
        .into_iter()
        .enumerate()
    {
        let floor_needed = !covered.iter().any(|&(lo, hi)| lo <= a + 1e-12 && hi >= b - 1e-12);
        for (j, coef) in basis.restricted_rows(a, b).into_iter().enumerate() {
            if (j == 0 && k > 0) || coef.iter().all(|&v| v == 0.0) {
                continue;
            }
            if floor_needed {
                rows.push(with_p(negated(&coef), 0.0));
                rhs.push(-SLACK_M);
            }
            rows.push(with_p(coef, -1.0));
            rhs.push(0.0);
        }
    }
    // Lift at mid-swing.
    rows.push(with_p(negated(&basis.value_row(0.5)), 0.0));
    rhs.push(-config.min_mid_swing_height_m);
    let mut cap = vec![0.0; n];
    cap[m] = 1.0;
    rows.push(cap);
    rhs.push(problem.max_step_height_m() - SLACK_M);

    let duration = problem.timing().duration_s;
    let scale = 2.0 * duration.powi(1 - 2 * basis.order() as i32);
    let hessian = basis.hessian();
    let p_rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i < m && j < m && i <= j {
                        scale * hessian[i][j]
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
    let mut cones = Vec::with_capacity(2);
    if equalities > 0 {
        cones.push(SupportedConeT::ZeroConeT(equalities));
    }
    cones.push(SupportedConeT::NonnegativeConeT(rows.len() - equalities));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .iterative_refinement_enable(config.iterative_refinement)
        .equilibrate_enable(config.equilibrate)
        .max_iter(config.max_iterations)
        .direct_solve_method(config.linear_solver.clarabel_name().to_owned())
        .build()
        .map_err(|e| failed(format!("settings: {e}")))?;
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &rhs, &cones, settings).map_err(|e| failed(format!("setup: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    Ok(Solved {
        pieces: basis.control_points(&sol.x[..m]),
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
