//! Bezier curves in normalised time τ ∈ [0, 1]: evaluation, derivatives, restriction to
//! a sub-interval (de Casteljau) and the Gram matrix of the Bernstein basis.

/// Binomial coefficient as f64.
pub fn binom(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Curves up to this many control points are evaluated without allocating.
const STACK_POINTS: usize = 24;

/// The curve's value at τ by de Casteljau (0 for no control points); on a stack buffer
/// up to `STACK_POINTS` (24) control points, on the heap beyond.
pub fn eval(ctrl: &[f64], tau: f64) -> f64 {
    fn levels(b: &mut [f64], tau: f64) -> f64 {
        for level in 1..b.len() {
            for i in 0..b.len() - level {
                b[i] = (1.0 - tau) * b[i] + tau * b[i + 1];
            }
        }
        b.first().copied().unwrap_or(0.0)
    }
    if ctrl.len() <= STACK_POINTS {
        let mut b = [0.0; STACK_POINTS];
        b[..ctrl.len()].copy_from_slice(ctrl);
        levels(&mut b[..ctrl.len()], tau)
    } else {
        levels(&mut ctrl.to_vec(), tau)
    }
}

/// Control points of the derivative d/dτ (one fewer).
pub fn derivative(ctrl: &[f64]) -> Vec<f64> {
    let n = ctrl.len().saturating_sub(1) as f64;
    ctrl.windows(2).map(|w| n * (w[1] - w[0])).collect()
}

/// Control points of the curve restricted to `[a, b] ⊆ [0, 1]`, reparametrised to [0, 1].
pub fn restrict(ctrl: &[f64], a: f64, b: f64) -> Vec<f64> {
    // Left part of the split at b: first point of each de Casteljau level.
    let mut levels = ctrl.to_vec();
    let mut left = Vec::with_capacity(ctrl.len());
    for level in 0..ctrl.len() {
        left.push(levels[0]);
        for i in 0..ctrl.len() - level - 1 {
            levels[i] = (1.0 - b) * levels[i] + b * levels[i + 1];
        }
    }
    if a <= 0.0 {
        return left;
    }
    // Right part of that at a/b: last point of each level.
    let s = a / b;
    let n = left.len();
    let mut right = vec![0.0; n];
    for level in 0..n {
        right[n - 1 - level] = left[n - 1 - level];
        for i in 0..n - level - 1 {
            left[i] = (1.0 - s) * left[i] + s * left[i + 1];
        }
    }
    right
}

/// The linear map from control points to the restricted control points (rows = the
/// restricted points, columns = the original ones).
pub fn restriction_matrix(degree: usize, a: f64, b: f64) -> Vec<Vec<f64>> {
    let n = degree + 1;
    let cols: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            restrict(&e, a, b)
        })
        .collect();
    (0..n).map(|i| (0..n).map(|j| cols[j][i]).collect()).collect()
}

/// `G[i][j] = ∫₀¹ B_i^k(τ) B_j^k(τ) dτ = C(k,i)·C(k,j) / ((2k+1)·C(2k, i+j))`.
pub fn gram(k: usize) -> Vec<Vec<f64>> {
    (0..=k)
        .map(|i| {
            (0..=k)
                .map(|j| binom(k, i) * binom(k, j) / ((2 * k + 1) as f64 * binom(2 * k, i + j)))
                .collect()
        })
        .collect()
}

/// The map from control points to the `r`-th derivative's control points.
pub fn derivative_matrix(degree: usize, r: usize) -> Vec<Vec<f64>> {
    let n = degree + 1;
    let mut m: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    for _ in 0..r {
        let k = m.len() - 1;
        m = (0..k)
            .map(|i| (0..n).map(|j| k as f64 * (m[i + 1][j] - m[i][j])).collect())
            .collect();
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    const CTRL: [f64; 6] = [0.0, 0.0, 0.3, 0.5, 0.0, 0.0];

    fn bernstein_eval(c: &[f64], t: f64) -> f64 {
        let n = c.len() - 1;
        c.iter()
            .enumerate()
            .map(|(i, ci)| ci * binom(n, i) * t.powi(i as i32) * (1.0 - t).powi((n - i) as i32))
            .sum()
    }

    #[test]
    fn de_casteljau_matches_bernstein() {
        for i in 0..=20 {
            let t = i as f64 / 20.0;
            assert!((eval(&CTRL, t) - bernstein_eval(&CTRL, t)).abs() < 1e-14);
        }
    }

    #[test]
    fn long_curves_are_evaluated_whole_on_the_heap() {
        // More control points than the stack buffer holds: the same value as Bernstein.
        let ctrl: Vec<f64> = (0..40).map(|i| f64::from(i % 7) * 0.1).collect();
        for i in 0..=20 {
            let t = f64::from(i) / 20.0;
            assert!((eval(&ctrl, t) - bernstein_eval(&ctrl, t)).abs() < 1e-12, "{t}");
        }
        assert_eq!(eval(&[], 0.5), 0.0);
    }

    #[test]
    fn restriction_reproduces_the_curve_on_the_sub_interval() {
        let (a, b) = (0.3, 0.55);
        let sub = restrict(&CTRL, a, b);
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let want = eval(&CTRL, a + (b - a) * s);
            assert!((eval(&sub, s) - want).abs() < 1e-14, "{s}");
        }
        let m = restriction_matrix(5, a, b);
        for (row, want) in m.iter().zip(&sub) {
            let got: f64 = row.iter().zip(CTRL).map(|(r, c)| r * c).sum();
            assert!((got - want).abs() < 1e-14);
        }
        // The convex hull bounds the curve on the sub-interval.
        let lo = sub.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((0..=100).all(|i| eval(&CTRL, a + (b - a) * i as f64 / 100.0) >= lo - 1e-15));
    }

    #[test]
    fn derivatives_and_gram_are_exact() {
        let d = derivative(&CTRL);
        let h = 1e-6;
        for t in [0.2, 0.5, 0.8] {
            let fd = (eval(&CTRL, t + h) - eval(&CTRL, t - h)) / (2.0 * h);
            assert!((eval(&d, t) - fd).abs() < 1e-8);
        }
        let dm = derivative_matrix(5, 2);
        let d2 = derivative(&d);
        for (row, want) in dm.iter().zip(&d2) {
            let got: f64 = row.iter().zip(CTRL).map(|(r, c)| r * c).sum();
            assert!((got - want).abs() < 1e-12);
        }
        // ∫ z² dτ by the Gram matrix against a midpoint sum.
        let g = gram(5);
        let quad: f64 = (0..6)
            .flat_map(|i| (0..6).map(move |j| (i, j)))
            .map(|(i, j)| CTRL[i] * g[i][j] * CTRL[j])
            .sum();
        let n = 200_000;
        let sum: f64 = (0..n)
            .map(|i| eval(&CTRL, (i as f64 + 0.5) / n as f64).powi(2))
            .sum::<f64>()
            / n as f64;
        assert!((quad - sum).abs() < 1e-9, "{quad} vs {sum}");
    }
}
