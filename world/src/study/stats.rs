//! The statistics of a study: a share with its 95 % Wilson score interval, and the exact
//! McNemar test of two backends walked on the same courses.

/// The normal quantile of a two-sided 95 % interval.
const Z_95: f64 = 1.959_963_984_540_054;

/// `k` successes of `n`, with the 95 % Wilson score interval of the share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Share {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
}

impl Share {
    /// The share `k / n`; `None` without trials.
    pub fn value(&self) -> Option<f64> {
        (self.n > 0).then(|| self.k as f64 / self.n as f64)
    }

    /// The 95 % Wilson score interval `(low, high)` of the share; `None` without trials.
    /// Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n.
    pub fn wilson_95(&self) -> Option<(f64, f64)> {
        let p = self.value()?;
        let n = self.n as f64;
        let z2 = Z_95 * Z_95;
        let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
        let half = Z_95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
        Some(((centre - half).max(0.0), (centre + half).min(1.0)))
    }
}

/// The walks of two backends paired by course and policy: where only one finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Paired {
    /// Pairs both finished.
    pub both: usize,
    /// Pairs only the first finished.
    pub first_only: usize,
    /// Pairs only the second finished.
    pub second_only: usize,
    /// Pairs neither finished.
    pub neither: usize,
}

impl Paired {
    /// Counts the pairs `(first finished, second finished)`.
    pub fn count(pairs: impl IntoIterator<Item = (bool, bool)>) -> Self {
        let mut out = Self {
            both: 0,
            first_only: 0,
            second_only: 0,
            neither: 0,
        };
        for pair in pairs {
            match pair {
                (true, true) => out.both += 1,
                (true, false) => out.first_only += 1,
                (false, true) => out.second_only += 1,
                (false, false) => out.neither += 1,
            }
        }
        out
    }

    /// The exact McNemar test's two-sided p-value: under the hypothesis that both finish
    /// as often, each discordant pair goes either way with probability ½, so the smaller
    /// count is binomial(discordant, ½); 1 without discordant pairs.
    pub fn mcnemar_p(&self) -> f64 {
        let n = self.first_only + self.second_only;
        let low = self.first_only.min(self.second_only);
        (2.0 * binomial_half_cdf(low, n)).min(1.0)
    }
}

/// P(X ≤ k) for X ~ binomial(n, ½), summed in log space so that no term overflows.
fn binomial_half_cdf(k: usize, n: usize) -> f64 {
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_choose = 0.0;
    let mut sum = 0.0;
    for i in 0..=k.min(n) {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        sum += (ln_choose + ln_half_n).exp();
    }
    sum.min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson's intervals as scipy 1.17 gives them
    /// (`binomtest(k, n).proportion_ci(method="wilson")`).
    #[test]
    fn wilson_intervals_match_scipy() {
        for (k, n, lo, hi) in [
            (8, 10, 0.490_162_472, 0.943_317_849),
            (0, 10, 0.0, 0.277_532_800),
            (10, 10, 0.722_467_200, 1.0),
            (11, 14, 0.524_107_694, 0.924_286_133),
            (990, 1000, 0.981_690_531, 0.994_559_246),
        ] {
            let (l, h) = Share { k, n }.wilson_95().unwrap();
            assert!(
                (l - lo).abs() < 1e-8 && (h - hi).abs() < 1e-8,
                "{k}/{n}: ({l}, {h})"
            );
        }
        assert_eq!(Share { k: 0, n: 0 }.wilson_95(), None);
    }

    /// Exact McNemar p-values as scipy gives them (`binomtest(min(b, c), b + c).pvalue`).
    #[test]
    fn mcnemar_matches_the_exact_binomial() {
        for (b, c, p) in [
            (1, 7, 0.070_312_5),
            (0, 5, 0.062_5),
            (3, 3, 1.0),
            (0, 0, 1.0),
            (10, 30, 0.002_221_433_773),
            (400, 460, 0.044_169_548_19),
        ] {
            let got = Paired {
                both: 0,
                first_only: b,
                second_only: c,
                neither: 0,
            }
            .mcnemar_p();
            assert!((got - p).abs() < 1e-9 * p, "{b}, {c}: {got} vs {p}");
        }
    }

    #[test]
    fn pairs_are_counted_by_who_finished() {
        let p = Paired::count([
            (true, true),
            (true, false),
            (false, true),
            (false, true),
            (false, false),
        ]);
        assert_eq!(
            p,
            Paired {
                both: 1,
                first_only: 1,
                second_only: 2,
                neither: 1
            }
        );
    }
}
