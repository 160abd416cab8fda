//! An uneven glass's target density, carried by the particles within one relaxation: each
//! particle's value and gradient where it started, extrapolated along its displacement since.

use crate::error::{Result, SphError};

/// Target densities of the particles of a relaxation (its tree order after [`Target::permute`]).
pub(super) struct Target<const D: usize> {
    /// rho_t where each particle started (any scale).
    value: Vec<f64>,
    /// grad rho_t there.
    grad: Vec<[f64; D]>,
    /// Each particle's displacement since (unwrapped).
    moved: Vec<[f64; D]>,
}

impl<const D: usize> Target<D> {
    /// Values and gradients at the start, one per particle; errors name `target`.
    pub(super) fn new(value: &[f64], grad: &[[f64; D]]) -> Result<Self> {
        let n = value.len();
        if grad.len() != n || !value.iter().all(|&v| v.is_finite() && v > 0.0) {
            return Err(SphError::invalid(
                "target",
                format!("needs finite densities > 0 and their gradients, one per particle ({n})"),
            ));
        }
        Ok(Target { value: value.to_vec(), grad: grad.to_vec(), moved: vec![[0.0; D]; n] })
    }

    /// Particles.
    pub(super) fn len(&self) -> usize {
        self.value.len()
    }

    /// Put the particles in the order `perm` (new position k holds old `perm[k]`).
    pub(super) fn permute(&mut self, perm: &[u32]) {
        self.value = perm.iter().map(|&p| self.value[p as usize]).collect();
        self.grad = perm.iter().map(|&p| self.grad[p as usize]).collect();
        self.moved = perm.iter().map(|&p| self.moved[p as usize]).collect();
    }

    /// Add the displacements of one iteration.
    pub(super) fn advance(&mut self, steps: &[[f64; D]]) {
        for (m, s) in self.moved.iter_mut().zip(steps) {
            for a in 0..D {
                m[a] += s[a];
            }
        }
    }

    // rho_t(x0 + dx) = rho_t(x0) + grad rho_t . dx, scaled so that sum_i m / rho_t,i = volume
    /// The targets where the particles are now, scaled to the box's mass (`mass` each,
    /// `volume` in all); a first-order step is kept above a tenth of the start's value.
    pub(super) fn densities(&self, mass: f64, volume: f64) -> Vec<f64> {
        let t: Vec<f64> = (0..self.value.len())
            .map(|i| {
                let dot: f64 = (0..D).map(|a| self.grad[i][a] * self.moved[i][a]).sum();
                (self.value[i] + dot).max(0.1 * self.value[i])
            })
            .collect();
        let c = t.iter().map(|v| mass / v).sum::<f64>() / volume;
        t.iter().map(|v| c * v).collect()
    }
}
