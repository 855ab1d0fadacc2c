//! The height curve's parametrisation: z(τ) over normalised time τ ∈ [0, 1] as Bezier
//! pieces whose control points are linear in the QP's variables.
//!
//! - `bezier`: one piece of degree `degree`; the variables are its free control points
//!   (the first and last two pinned to 0 for z = ż = 0 at lift-off and touch-down, three
//!   with z̈ = 0 too).
//! - `cubic`: the thesis's `cubicpolytraj` — cubic pieces between waypoints at fixed
//!   fractions of the swing, z = ż = 0 at both ends. The variables are the interior
//!   waypoint heights, and with `velocities = "free"` or `"spline"` their velocities too;
//!   `"spline"` adds equalities for a continuous acceleration (a cubic spline). A piece
//!   from waypoint k to k+1 of length L in τ has the Bernstein control points
//!   `h_k, h_k + L·v_k/3, h_{k+1} − L·v_{k+1}/3, h_{k+1}` (v = dz/dτ), so with zero
//!   velocities it is exactly `h_k + (h_{k+1} − h_k)(3s² − 2s³)`.
//!
//! Every constraint the QP certifies is a row over the variables of one piece's control
//! points restricted to a sub-interval (de Casteljau): the convex-hull certificate is the
//! same for both shapes.

use crate::bezier;
use crate::config::{Config, Objective, Shape, Velocities};

/// One Bezier piece of z over `[start, end]` in τ.
#[derive(Debug, Clone)]
struct Piece {
    start: f64,
    end: f64,
    /// Control points as rows over the variables (degree + 1 rows).
    map: Vec<Vec<f64>>,
}

impl Piece {
    fn degree(&self) -> usize {
        self.map.len() - 1
    }
}

/// z(τ) as pieces linear in the variables, with the smoothness objective's quadratic form.
#[derive(Debug, Clone)]
pub struct Basis {
    pieces: Vec<Piece>,
    vars: usize,
    /// `∫₀¹ (d^r z/dτ^r)² dτ` as a quadratic form over the variables.
    hessian: Vec<Vec<f64>>,
    /// Rows over the variables that must be 0 (a spline's continuous acceleration).
    equalities: Vec<Vec<f64>>,
    order: usize,
    describe: String,
}

impl Basis {
    /// The parametrisation `config` (validated) asks for.
    pub fn new(config: &Config) -> Self {
        let order = match config.objective {
            Objective::Acceleration => 2,
            Objective::Jerk => 3,
        };
        let (pieces, vars, equalities, describe) = match config.shape {
            Shape::Bezier => bezier_pieces(config),
            Shape::Cubic => cubic_pieces(config),
        };
        let hessian = hessian(&pieces, vars, order);
        Self {
            pieces,
            vars,
            hessian,
            equalities,
            order,
            describe,
        }
    }

    /// Number of variables.
    pub fn vars(&self) -> usize {
        self.vars
    }

    /// The derivative order of the smoothness objective (2 or 3).
    pub fn order(&self) -> usize {
        self.order
    }

    /// The objective's quadratic form over the variables (unscaled by the duration).
    pub fn hessian(&self) -> &[Vec<f64>] {
        &self.hessian
    }

    /// Rows over the variables that must be 0.
    pub fn equalities(&self) -> &[Vec<f64>] {
        &self.equalities
    }

    /// The pieces' boundaries in τ: 0, every interior waypoint, 1.
    pub fn breaks(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.pieces.iter().map(|p| p.start).collect();
        b.push(1.0);
        b
    }

    /// What the curve is, for messages: "a degree-10 Bezier height", ...
    pub fn describe(&self) -> &str {
        &self.describe
    }

    /// The piece that holds `[a, b]` (by its middle).
    fn piece_of(&self, a: f64, b: f64) -> &Piece {
        let mid = 0.5 * (a + b);
        let i = self.pieces.partition_point(|p| p.start <= mid).saturating_sub(1);
        &self.pieces[i]
    }

    /// The control points of z restricted to `[a, b]` (inside one piece), as rows over
    /// the variables: the curve on `[a, b]` lies in their convex hull.
    pub fn restricted_rows(&self, a: f64, b: f64) -> Vec<Vec<f64>> {
        let piece = self.piece_of(a, b);
        let len = piece.end - piece.start;
        let r = bezier::restriction_matrix(piece.degree(), (a - piece.start) / len, (b - piece.start) / len);
        r.iter().map(|row| combine(row, &piece.map, self.vars)).collect()
    }

    /// z(τ) as a row over the variables.
    pub fn value_row(&self, tau: f64) -> Vec<f64> {
        let piece = self.piece_of(tau, tau);
        let s = ((tau - piece.start) / (piece.end - piece.start)).clamp(0.0, 1.0);
        let n = piece.degree();
        let weights: Vec<f64> = (0..=n)
            .map(|i| bezier::binom(n, i) * s.powi(i as i32) * (1.0 - s).powi((n - i) as i32))
            .collect();
        combine(&weights, &piece.map, self.vars)
    }

    /// Every piece's control points for the variables `x`.
    pub fn control_points(&self, x: &[f64]) -> Vec<Vec<f64>> {
        self.pieces
            .iter()
            .map(|p| p.map.iter().map(|row| dot(row, x)).collect())
            .collect()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `Σ_i weights[i] · rows[i]`, a row over `vars` variables.
fn combine(weights: &[f64], rows: &[Vec<f64>], vars: usize) -> Vec<f64> {
    let mut out = vec![0.0; vars];
    for (w, row) in weights.iter().zip(rows) {
        for (o, r) in out.iter_mut().zip(row) {
            *o += w * r;
        }
    }
    out
}

type Pieces = (Vec<Piece>, usize, Vec<Vec<f64>>, String);

fn bezier_pieces(config: &Config) -> Pieces {
    let degree = config.degree;
    let pinned = if config.zero_end_acceleration { 3 } else { 2 };
    let free: Vec<usize> = (pinned..=degree - pinned).collect();
    let map = (0..=degree)
        .map(|i| free.iter().map(|&j| f64::from(u8::from(i == j))).collect())
        .collect();
    let piece = Piece {
        start: 0.0,
        end: 1.0,
        map,
    };
    (
        vec![piece],
        free.len(),
        Vec::new(),
        format!("degree-{degree} Bezier height"),
    )
}

fn cubic_pieces(config: &Config) -> Pieces {
    let n = config.waypoints;
    let fractions = config.waypoint_fractions();
    let with_velocities = config.velocities != Velocities::Zero;
    let vars = if with_velocities { 2 * n } else { n };
    // τ of every waypoint, the ends included; the variables of its height and velocity.
    let taus: Vec<f64> = std::iter::once(0.0).chain(fractions).chain([1.0]).collect();
    let height = |k: usize| (1..=n).contains(&k).then(|| k - 1);
    let velocity = |k: usize| (with_velocities && (1..=n).contains(&k)).then(|| n + k - 1);
    let unit = |var: Option<usize>, scale: f64| {
        let mut row = vec![0.0; vars];
        if let Some(v) = var {
            row[v] = scale;
        }
        row
    };
    let add = |a: Vec<f64>, b: Vec<f64>| a.iter().zip(&b).map(|(x, y)| x + y).collect::<Vec<f64>>();
    let pieces: Vec<Piece> = (0..=n)
        .map(|k| {
            let len = taus[k + 1] - taus[k];
            Piece {
                start: taus[k],
                end: taus[k + 1],
                map: vec![
                    unit(height(k), 1.0),
                    add(unit(height(k), 1.0), unit(velocity(k), len / 3.0)),
                    add(unit(height(k + 1), 1.0), unit(velocity(k + 1), -len / 3.0)),
                    unit(height(k + 1), 1.0),
                ],
            }
        })
        .collect();
    let equalities = if config.velocities == Velocities::Spline {
        // d²z/dτ² at the end of piece k−1 equals that at the start of piece k.
        (1..=n)
            .map(|k| {
                let (left, right) = (&pieces[k - 1], &pieces[k]);
                let (l0, l1) = (left.end - left.start, right.end - right.start);
                let end_acc = second_difference(&left.map[1], &left.map[2], &left.map[3], 1.0 / (l0 * l0));
                let start_acc =
                    second_difference(&right.map[2], &right.map[1], &right.map[0], 1.0 / (l1 * l1));
                end_acc.iter().zip(&start_acc).map(|(a, b)| a - b).collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let kind = match config.velocities {
        Velocities::Zero => "zero velocities",
        Velocities::Free => "free velocities",
        Velocities::Spline => "a cubic spline",
    };
    let describe = format!("piecewise cubic height through {n} waypoint(s) with {kind}");
    (pieces, vars, equalities, describe)
}

/// `scale · (a − 2b + c)` row-wise: a cubic piece's second derivative at an end, times
/// 1/6 (the common factor cancels in the equality).
fn second_difference(a: &[f64], b: &[f64], c: &[f64], scale: f64) -> Vec<f64> {
    a.iter()
        .zip(b)
        .zip(c)
        .map(|((a, b), c)| scale * (a - 2.0 * b + c))
        .collect()
}

/// `Σ_pieces L^(1−2r) · Mᵀ D_rᵀ G D_r M`: the integral over τ of the squared r-th
/// derivative, each piece's in its own parameter s = (τ − start) / L.
fn hessian(pieces: &[Piece], vars: usize, order: usize) -> Vec<Vec<f64>> {
    let mut h = vec![vec![0.0; vars]; vars];
    for piece in pieces {
        let degree = piece.degree();
        let d = bezier::derivative_matrix(degree, order);
        let g = bezier::gram(degree - order);
        // D_r M: the r-th derivative's control points as rows over the variables.
        let dm: Vec<Vec<f64>> = d.iter().map(|row| combine(row, &piece.map, vars)).collect();
        let weight = (piece.end - piece.start).powi(1 - 2 * order as i32);
        for (a, ga) in g.iter().enumerate() {
            for (b, gab) in ga.iter().enumerate() {
                for (i, hi) in h.iter_mut().enumerate() {
                    for (j, hij) in hi.iter_mut().enumerate() {
                        *hij += weight * dm[a][i] * gab * dm[b][j];
                    }
                }
            }
        }
    }
    h
}

#[cfg(test)]
mod tests;
