//! `bench --shard K/N`: the K-th of N deterministic parts of a study, by course.

use std::fmt;
use std::str::FromStr;

/// The K-th (1-based) of N shards: course `i` (in the suite's order) belongs to shard
/// `i mod N + 1`, so every shard gets a share of every part of the suite, and all walks of
/// a course are in one shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    k: usize,
    n: usize,
}

impl Shard {
    /// The whole study.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// The `k`-th of `n` shards, `1 ≤ k ≤ n`.
    pub fn new(k: usize, n: usize) -> Result<Self, String> {
        if n == 0 || k == 0 || k > n {
            return Err(format!("shard {k}/{n}: K must be in 1..=N and N at least 1"));
        }
        Ok(Self { k, n })
    }

    /// Whether the course at `index` in the suite belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n + 1 == self.k
    }

    /// Which shard (1-based).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Of how many.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Whether this is the whole study.
    pub fn is_all(&self) -> bool {
        self.n == 1
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a shard K/N (e.g. 3/8)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Shard::new(k, n)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_courses_into_disjoint_parts_that_cover_them() {
        let n = 3;
        let shards: Vec<Shard> = (1..=n).map(|k| format!("{k}/{n}").parse().unwrap()).collect();
        for i in 0..10 {
            assert_eq!(shards.iter().filter(|s| s.contains(i)).count(), 1, "course {i}");
        }
        assert!(Shard::ALL.contains(7) && Shard::ALL.is_all());
        assert_eq!(shards[1].to_string(), "2/3");
    }

    #[test]
    fn a_bad_shard_is_named() {
        for bad in ["0/3", "4/3", "1/0", "3", "a/b", "1/-2"] {
            let err = bad.parse::<Shard>().unwrap_err();
            assert!(err.contains("shard"), "{bad}: {err}");
        }
    }
}
