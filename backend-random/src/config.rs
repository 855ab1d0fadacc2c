//! The backend's settings: every constant of algorithm 10, and the variants.

use planner_api::Validate;
use serde::{Deserialize, Serialize};

/// Which search runs over the (mult, height) cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Algorithm 10 as written: Gaussian sampling around the best point, shrinking on
    /// every improvement, stopping at the first feasible point.
    #[default]
    Thesis,
    /// argmin's Nelder–Mead on the penalised cost (lowest feasible peak).
    NelderMead,
    /// argmin's particle swarm on the penalised cost (lowest feasible peak).
    ParticleSwarm,
}

/// Settings of the randomized CFFTG backend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Search method. Not a settings key: an application chooses it (exoplan by the
    /// backend's name: `random`, `nelder-mead`, `particle-swarm`), so a config file cannot
    /// say one thing while the backend name says another.
    #[serde(skip)]
    pub method: Method,
    /// Seed of the random draws (thesis and particle swarm); same seed, same plan.
    pub seed: u64,
    /// Most candidates evaluated (thesis), or solver iterations (variants).
    pub max_iterations: u64,
    /// Initial mean of mult (the peak is at duration/mult). Thesis: 2.
    pub initial_mult: f64,
    /// Initial standard deviation of mult. Thesis: 2.
    pub sigma_mult: f64,
    /// Initial standard deviation of the height (m). The text's "0.03 cm" is a slip;
    /// read as the pseudocode's `varianceHeight` = 0.03 m², σ = √0.03 = 0.173 m, which
    /// reproduces the thesis's iteration counts (σ = 0.03 m stalls, see the crate docs).
    pub sigma_height_m: f64,
    /// Divisor of sigma_mult on each improvement. Thesis text: 2 (pseudocode: 2).
    pub shrink_mult: f64,
    /// Divisor of sigma_height_m on each improvement. Thesis text: 1.5 (pseudocode: 2).
    pub shrink_height: f64,
    /// Clearance the trajectory must keep above the enlarged obstacle (m). Thesis: 0.
    pub clearance_margin_m: f64,
    /// Candidates without improvement after which the sigmas return to their initial
    /// values around the best point (0: never, algorithm 10 as printed). Algorithm 10's
    /// sigmas shrink on every improvement, so its means can drift only a bounded distance
    /// (σ·s/(s−1): 6 cm of height with the thesis's constants) and it stalls short of
    /// most of the thesis's own experiments; see the crate docs.
    pub stall_reset_iterations: u64,
    /// Most redraws of a candidate that breaks a limit before the search gives up.
    pub max_redraws: u64,
    /// Particles of the swarm variant.
    pub particles: usize,
    /// Weight of the clearance violation in the variants' penalised cost (per m).
    pub penalty_weight: f64,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            method: Method::Thesis,
            seed: 1,
            max_iterations: 2000,
            initial_mult: 2.0,
            sigma_mult: 2.0,
            sigma_height_m: 0.03f64.sqrt(),
            shrink_mult: 2.0,
            shrink_height: 1.5,
            clearance_margin_m: 0.0,
            stall_reset_iterations: 10,
            max_redraws: 10_000,
            particles: 24,
            penalty_weight: 10.0,
        }
    }
}

/// A setting out of range.
pub type ConfigError = planner_api::SettingError;

impl Validate for Config {
    const SECTION: &'static str = "planner.random";

    /// Checks every setting; the error names it.
    fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, value: f64, expected| Err(Self::invalid(field, value, expected));
        if self.max_iterations == 0 {
            return err("max_iterations", 0.0, ">= 1");
        }
        if self.max_redraws == 0 {
            return err("max_redraws", 0.0, ">= 1");
        }
        if self.particles < 2 {
            return err("particles", self.particles as f64, ">= 2");
        }
        if !(self.initial_mult.is_finite() && self.initial_mult > 1.0) {
            return err(
                "initial_mult",
                self.initial_mult,
                "finite and > 1 (peak inside the swing)",
            );
        }
        for (field, v) in [
            ("sigma_mult", self.sigma_mult),
            ("sigma_height_m", self.sigma_height_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(field, v, "finite and > 0");
            }
        }
        for (field, v) in [
            ("shrink_mult", self.shrink_mult),
            ("shrink_height", self.shrink_height),
        ] {
            if !(v.is_finite() && v >= 1.0) {
                return err(field, v, "finite and >= 1");
            }
        }
        if !(self.clearance_margin_m.is_finite() && self.clearance_margin_m >= 0.0) {
            return err("clearance_margin_m", self.clearance_margin_m, "finite and >= 0");
        }
        if !(self.penalty_weight.is_finite() && self.penalty_weight > 1.0) {
            return err("penalty_weight", self.penalty_weight, "finite and > 1");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_thesis_text() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!((c.shrink_mult, c.shrink_height), (2.0, 1.5));
        assert_eq!((c.initial_mult, c.sigma_mult), (2.0, 2.0));
        assert!((c.sigma_height_m * c.sigma_height_m - 0.03).abs() < 1e-12);
    }

    #[test]
    fn bad_settings_are_named() {
        type Edit = fn(&mut Config);
        let cases: [(&str, Edit); 6] = [
            ("max_iterations", |c| c.max_iterations = 0),
            ("initial_mult", |c| c.initial_mult = 1.0),
            ("sigma_height_m", |c| c.sigma_height_m = f64::NAN),
            ("shrink_height", |c| c.shrink_height = 0.5),
            ("clearance_margin_m", |c| c.clearance_margin_m = -0.01),
            ("particles", |c| c.particles = 1),
        ];
        for (field, edit) in cases {
            let mut c = Config::default();
            edit(&mut c);
            let e = c.validate().unwrap_err();
            assert_eq!(e.key, field);
            assert!(e.to_string().contains(field));
        }
    }

    #[test]
    fn unknown_keys_and_the_method_key_are_rejected() {
        let e = toml::from_str::<Config>("methd = \"thesis\"").unwrap_err();
        assert!(e.to_string().contains("methd"), "{e}");
        // The method is the application's choice, never a file's.
        let e = toml::from_str::<Config>("method = \"nelder-mead\"").unwrap_err();
        assert!(e.to_string().contains("method"), "{e}");
        let c: Config = toml::from_str("seed = 3").unwrap();
        assert_eq!((c.method, c.seed), (Method::Thesis, 3));
    }
}
