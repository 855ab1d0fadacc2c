//! argmin's derivative-free solvers over the same (mult, height) cost.

use argmin::core::{Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::Config;
use crate::cost::SwingCost;

/// What a variant found: the best `(mult, height_m)` and the iterations it took.
pub struct VariantResult {
    /// Best mult.
    pub mult: f64,
    /// Best height (m).
    pub height_m: f64,
    /// Solver iterations.
    pub iterations: u64,
    /// argmin's termination reason, in words.
    pub termination: String,
}

/// Nelder–Mead from a simplex around `(initial_mult, initial_height_m)`.
pub fn nelder_mead(cost: SwingCost, config: &Config, initial_height_m: f64) -> Result<VariantResult, Error> {
    let (m, h) = (config.initial_mult, initial_height_m);
    let simplex = vec![vec![m, h], vec![m + 0.5, h], vec![m, h + 0.05]];
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-7)?;
    let res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(config.max_iterations))
        .timer(false)
        .run()?;
    let state = res.state();
    let best = state.get_best_param().cloned().unwrap_or_default();
    finish(
        &best,
        state.get_iter(),
        state.get_termination_reason().map(|r| r.text().to_owned()),
    )
}

/// Particle swarm over `mult ∈ [1, 4]`, `height ∈ [0, max step height]`, seeded.
pub fn particle_swarm(cost: SwingCost, config: &Config, max_height_m: f64) -> Result<VariantResult, Error> {
    let bounds = (vec![1.0, 0.0], vec![4.0, max_height_m]);
    let solver = ParticleSwarm::new(bounds, config.particles)
        .with_rng_generator(ChaCha8Rng::seed_from_u64(config.seed));
    let res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(config.max_iterations.min(200)))
        .timer(false)
        .run()?;
    let state = res.state();
    let best = state
        .best_individual
        .as_ref()
        .map(|p| p.position.clone())
        .unwrap_or_default();
    finish(
        &best,
        state.get_iter(),
        state.get_termination_reason().map(|r| r.text().to_owned()),
    )
}

fn finish(best: &[f64], iterations: u64, reason: Option<String>) -> Result<VariantResult, Error> {
    match best {
        [mult, height_m] => Ok(VariantResult {
            mult: *mult,
            height_m: *height_m,
            iterations,
            termination: reason.unwrap_or_default(),
        }),
        _ => Err(argmin::argmin_error!(
            PotentialBug,
            "solver returned no best point"
        )),
    }
}
