//! The QP: variables, constraints, objective, and the call to Clarabel.
//!
//! Variables: those of the height curve's basis (`basis::Basis`) `x` (a Bezier's free control points,
//! or a cubic's waypoint heights and velocities) and an epigraph variable `p` for the
//! peak. Constraints, all `A·[x; p] ≤ b` (and the basis's equalities `= 0`); every
//! sub-interval below lies inside one piece of the curve:
//! - clearance: on every sub-interval of τ whose y range meets f2, every control point
//!   of the restricted curve (de Casteljau) lies above the highest f2 there; by the
//!   convex-hull property the whole sub-curve does (a sub-interval with an end more than
//!   `edge_tolerance_m` below that height is halved, up to `edge_refinements` times: at
//!   its ends, halving would lower the bound by no more);
//! - floor and peak: on each of `bound_subintervals` restrictions, every control point
//!   lies in `[0, p]`, `p <= max step height`, so 0 <= z <= max over the whole swing
//!   (the hull of the whole curve's control polygon would be far too loose);
//! - lift: z(½) >= `min_mid_swing_height_m`.
//!
//! Objective: `T^(1−2r)·xᵀ H x + w·p`, the integral of the squared r-th time derivative
//! (r = 2 acceleration, 3 jerk; H from the Bernstein Gram matrix, see `basis::Basis`) plus the
//! peak.
//! Constraints are tightened by [`SLACK_M`] so that an interior-point solution within its
//! tolerance still satisfies them exactly.

use std::sync::Mutex;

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
    /// Whether the last problem's solver was updated with this one's data (same shape)
    /// instead of set up afresh.
    pub reused: bool,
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
        // Halving lowers the bound at an end only by what that end lies below `h` (an end
        // outside f2 lies at the floor).
        let near_top = |y: f64| {
            f2.height_at(y)
                .is_some_and(|e| e <= h && h - e <= config.edge_tolerance_m)
        };
        if !(near_top(ya) && near_top(yb)) && depth < config.edge_refinements {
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

/// One sub-interval `(a, b)` of τ and the curve's control points restricted to it, as
/// rows over the variables.
type Block = ((f64, f64), Vec<Vec<f64>>);

/// The floor and peak bounds' sub-intervals and their restricted control points, which
/// depend only on the basis and the settings: built once per planner.
#[derive(Debug, Clone)]
pub struct Bounds {
    /// Per sub-interval `(a, b)` of the bound split: its rows over the variables.
    blocks: Vec<Block>,
    /// The basis's pieces' boundaries.
    breaks: Vec<f64>,
}

impl Bounds {
    /// The bounds of `basis` under `config`.
    pub fn new(basis: &Basis, config: &Config) -> Self {
        let breaks = basis.breaks();
        let blocks = uniform_split(config.bound_subintervals, &breaks)
            .into_iter()
            .map(|(a, b)| ((a, b), basis.restricted_rows(a, b)))
            .collect();
        Self { blocks, breaks }
    }
}

/// The constraint rows `A·[x; p] ≤ b` (and `= 0`), dense and row-major.
struct Rows {
    /// Columns: the basis's variables and `p`.
    n: usize,
    a: Vec<f64>,
    rhs: Vec<f64>,
}

impl Rows {
    fn new(n: usize) -> Self {
        Self {
            n,
            a: Vec::with_capacity(256 * n),
            rhs: Vec::with_capacity(256),
        }
    }

    /// The row `sign · coef + p_coef · p`, bounded by `rhs`.
    fn push(&mut self, coef: &[f64], sign: f64, p_coef: f64, rhs: f64) {
        self.a.extend(coef.iter().map(|v| sign * v));
        self.a.push(p_coef);
        self.rhs.push(rhs);
    }

    fn len(&self) -> usize {
        self.rhs.len()
    }

    /// Column-major CSC (the zeros left out).
    fn csc(&self) -> CscMatrix<f64> {
        let (n, rows) = (self.n, self.len());
        let mut colptr = Vec::with_capacity(n + 1);
        let (mut rowval, mut nzval) = (Vec::with_capacity(rows * n), Vec::with_capacity(rows * n));
        colptr.push(0);
        for j in 0..n {
            for i in 0..rows {
                let v = self.a[i * n + j];
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(rows, n, colptr, rowval, nzval)
    }
}

/// The upper triangle of `scale · hessian` in CSC, over `n` variables (the Hessian's
/// and zero columns after them).
fn upper_csc(hessian: &[Vec<f64>], scale: f64, n: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    colptr.push(0);
    for j in 0..n {
        for (i, row) in hessian.iter().enumerate().take(j + 1) {
            let v = row.get(j).map_or(0.0, |h| scale * h);
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// The last solver, for the next problem of the same shape (the sparsity of `P` and `A`,
/// which Clarabel's data update checks; the cones follow from `A`'s rows and the basis's
/// equalities): a node plans nearly the same step frame after frame, and the update skips
/// the setup (the KKT system's ordering and symbolic factorisation). Not used with
/// equilibration, whose scaling an update keeps from the first problem. A clone starts
/// empty.
#[derive(Default)]
pub struct SolverCache(Mutex<Option<DefaultSolver<f64>>>);

impl std::fmt::Debug for SolverCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SolverCache")
    }
}

impl Clone for SolverCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// Builds and solves the QP of `problem` (whose timing carries the delay to use), with
/// the cached solver when the problem has its shape.
pub fn solve(
    basis: &Basis,
    bounds: &Bounds,
    cache: &SolverCache,
    config: &Config,
    problem: &SwingProblem,
) -> Result<Solved, PlanError> {
    let breaks = &bounds.breaks;
    let intervals = clearance_intervals(problem, config, breaks)?;
    let m = basis.vars();
    let n = m + 1;
    let mut rows = Rows::new(n);
    // Equalities first: Clarabel's zero cone, then the inequalities' nonnegative cone.
    for e in basis.equalities() {
        rows.push(e, 1.0, 0.0, 0.0);
    }
    let equalities = rows.len();
    let mut prev: Option<(f64, f64)> = None;
    for &(a, b, h) in &intervals {
        let need = h + config.clearance_margin_m + SLACK_M;
        for (j, r) in basis.restricted_rows(a, b).iter().enumerate() {
            // The first point of a sub-curve is the last of its left neighbour.
            if j == 0 && prev.is_some_and(|(pb, ph)| (pb - a).abs() < 1e-12 && ph >= h) {
                continue;
            }
            rows.push(r, -1.0, 0.0, -need);
        }
        prev = Some((b, h));
    }
    // Floor and peak, certified on the hulls of `bound_subintervals` restrictions; the
    // floor rows are redundant where clearance rows already hold the curve up.
    let covered = merged(&intervals);
    for (k, &((a, b), ref block)) in bounds.blocks.iter().enumerate() {
        let floor_needed = !covered.iter().any(|&(lo, hi)| lo <= a + 1e-12 && hi >= b - 1e-12);
        for (j, coef) in block.iter().enumerate() {
            if (j == 0 && k > 0) || coef.iter().all(|&v| v == 0.0) {
                continue;
            }
            if floor_needed {
                rows.push(coef, -1.0, 0.0, -SLACK_M);
            }
            rows.push(coef, 1.0, -1.0, 0.0);
        }
    }
    // Lift at mid-swing.
    rows.push(&basis.value_row(0.5), -1.0, 0.0, -config.min_mid_swing_height_m);
    rows.push(&vec![0.0; m], 1.0, 1.0, problem.max_step_height_m() - SLACK_M);

    let duration = problem.timing().duration_s;
    let scale = 2.0 * duration.powi(1 - 2 * basis.order() as i32);
    let p = upper_csc(basis.hessian(), scale, n);
    let mut q = vec![0.0; n];
    q[m] = config.peak_weight;
    let a = rows.csc();
    // A planner used by several threads at once solves afresh rather than waiting.
    let mut slot = (!config.equilibrate).then(|| cache.0.try_lock().ok()).flatten();
    let reused = slot.as_mut().and_then(|s| s.take()).and_then(|mut solver| {
        let fits = solver.update_data(&p, &q, &a, &rows.rhs).is_ok();
        fits.then_some(solver)
    });
    let was_reused = reused.is_some();
    let mut solver = match reused {
        Some(solver) => solver,
        None => {
            let mut cones = Vec::with_capacity(2);
            if equalities > 0 {
                cones.push(SupportedConeT::ZeroConeT(equalities));
            }
            cones.push(SupportedConeT::NonnegativeConeT(rows.len() - equalities));
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                // No row is removed, so that the data can be updated.
                .presolve_enable(false)
                .iterative_refinement_enable(config.iterative_refinement)
                .equilibrate_enable(config.equilibrate)
                .max_iter(config.max_iterations)
                .direct_solve_method(config.linear_solver.clarabel_name().to_owned())
                .build()
                .map_err(|e| failed(format!("settings: {e}")))?;
            DefaultSolver::new(&p, &q, &a, &rows.rhs, &cones, settings)
                .map_err(|e| failed(format!("setup: {e}")))?
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let solved = Solved {
        pieces: basis.control_points(&sol.x[..m]),
        status: sol.status,
        objective: sol.obj_val,
        iterations: sol.iterations,
        rows: rows.len(),
        certified_intervals: intervals.len(),
        reused: was_reused,
    };
    if let Some(slot) = slot.as_mut() {
        **slot = Some(solver);
    }
    Ok(solved)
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
    use planner_api::ExoParams;
    use planner_api::testing::thesis_experiments;

    /// Solves with a planner's pieces, through `cache`.
    fn solve_with(cache: &SolverCache, problem: &SwingProblem) -> Solved {
        solve_under(&Config::default(), cache, problem)
    }

    /// Solves under `config`, through `cache`.
    fn solve_under(config: &Config, cache: &SolverCache, problem: &SwingProblem) -> Solved {
        let config = config.clone();
        let basis = Basis::new(&config);
        let bounds = Bounds::new(&basis, &config);
        solve(&basis, &bounds, cache, &config, problem).expect("solves")
    }

    #[test]
    fn a_reused_solver_solves_as_a_fresh_one() {
        let params = planner_api::Checked::<ExoParams>::default();
        let mut changed = 0;
        for e in thesis_experiments() {
            // The same scene with its obstacles 5 mm taller: the same rows, other bounds.
            let mut taller = e.clone();
            taller.boxes.iter_mut().for_each(|b| b.2 += 0.005);
            let (first, second) = (e.problem(&params), taller.problem(&params));
            let cache = SolverCache::default();
            let before = solve_with(&cache, &first);
            let again = solve_with(&cache, &second);
            let fresh = solve_with(&SolverCache::default(), &second);
            assert!(!before.reused && !fresh.reused, "{}", e.name);
            assert!(again.reused, "{}: the shape changed", e.name);
            assert_eq!(again.status, fresh.status, "{}", e.name);
            changed += usize::from(before.pieces != fresh.pieces);
            assert_eq!(again.pieces, fresh.pieces, "{}", e.name);
            assert_eq!(again.iterations, fresh.iterations, "{}", e.name);
        }
        // Where the obstacle holds the curve up, the taller one moved it.
        assert!(changed >= 4, "{changed} of 6 moved");
    }

    #[test]
    fn a_rough_top_is_not_halved_all_over() {
        use planner_api::{DEFAULT_BIN_M, HeightProfile, SwingPlanner};
        let params = planner_api::Checked::<ExoParams>::default();
        let exact = Config {
            edge_tolerance_m: 0.0,
            ..Config::default()
        };
        // Thesis (a)'s box with a top uneven by up to a millimetre, as perceived: voxel
        // centroids a little lower at its ends.
        let e = &thesis_experiments()[0];
        let (near, far, h) = e.boxes[0];
        let rough = HeightProfile::from_boxes(
            &[
                (near, near + 0.03, h - 0.0007),
                (near + 0.03, far - 0.03, h),
                (far - 0.03, far - 0.01, h - 0.0003),
                (far - 0.01, far, h - 0.001),
            ],
            DEFAULT_BIN_M,
        )
        .unwrap();
        let problem = SwingProblem::from_gait(&params, e.support_heel_y_m, e.goal_y_m, rough).unwrap();
        let plan = |config: &Config| {
            let planner = crate::QpPlanner::new(config.clone()).unwrap();
            // The referee judges the plan: it must clear the rough top.
            planner.plan(&problem).unwrap()
        };
        let (halved, tolerant) = (plan(&exact), plan(&Config::default()));
        let rows = |p: &planner_api::SwingPlan| p.stats().extra["rows"];
        assert!(
            rows(&tolerant) + 20.0 <= rows(&halved),
            "{} rows against {}",
            rows(&tolerant),
            rows(&halved)
        );
        // Halving the ends within 5 mm lowers no bound by more than 5 mm.
        let dz = tolerant.peak_height_m() - halved.peak_height_m();
        assert!((-1e-6..=0.005).contains(&dz), "peak {dz} m higher");
        // A flat top's edges are halved alike.
        let flat = e.problem(&params);
        let (a, b) = (
            solve_under(&exact, &SolverCache::default(), &flat),
            solve_under(&Config::default(), &SolverCache::default(), &flat),
        );
        assert_eq!((a.rows, &a.pieces), (b.rows, &b.pieces));
    }

    #[test]
    fn equilibration_sets_up_afresh() {
        // An update keeps the first problem's scaling: with equilibration, never reused.
        let config = Config {
            equilibrate: true,
            ..Config::default()
        };
        let problem = thesis_experiments()[0].problem(&planner_api::Checked::<ExoParams>::default());
        let cache = SolverCache::default();
        let first = solve_under(&config, &cache, &problem);
        let again = solve_under(&config, &cache, &problem);
        assert!(!first.reused && !again.reused);
        assert_eq!(first.pieces, again.pieces);
    }

    #[test]
    fn another_shape_sets_up_afresh() {
        let params = planner_api::Checked::<ExoParams>::default();
        let experiments = thesis_experiments();
        let cache = SolverCache::default();
        let mut last_rows = None;
        for e in &experiments {
            let solved = solve_with(&cache, &e.problem(&params));
            let fresh = solve_with(&SolverCache::default(), &e.problem(&params));
            assert_eq!(solved.pieces, fresh.pieces, "{}", e.name);
            if last_rows.is_some_and(|r| r != solved.rows) {
                assert!(
                    !solved.reused,
                    "{}: {} rows after {last_rows:?}",
                    e.name, solved.rows
                );
            }
            last_rows = Some(solved.rows);
        }
    }
}
