//! Pressure-energy SPH (Hopkins 2013, MNRAS 428, 2840, "H13"; Saitoh & Makino 2013, ApJ 768,
//! 44): the pressure is itself a kernel estimate, `P_i = (gamma - 1) sum_j m_j u_j W_ij(h_i)`,
//! smooth across a contact discontinuity where the density jumps but the pressure does not, so
//! that no spurious surface tension holds back mixing (Kelvin-Helmholtz, the square test).
//!
//! H13's pressure-energy equations (his eqs. 16-18, the ones SWIFT's PressureEnergy scheme
//! follows) come from his general Lagrangian with weights `x_j = (gamma - 1) m_j u_j`. With
//! the smoothing length tied to the mass density instead of the number density (`x~_j = m_j`,
//! `y~_i = rho_i`, as everywhere in sphkit), his grad-h factor becomes `f_ij = 1 - A_i / u_j`
//! with `A_i = h_i (dU_i/dh_i) / (d rho_i Omega_i)`, where `U_i = sum_j m_j u_j W_ij(h_i)` and
//! Omega the density's own grad-h term; the force loop uses
//! `(gamma - 1)^2 m_j u_i u_j f_ij / P_i = (gamma - 1) m_j u_i (u_j - A_i) / U_i`, which for a
//! uniform u is exactly density-energy SPH's `m_j P_i / (Omega_i rho_i^2)`.

use crate::kernel::Kernel;

/// The smoothed energy density of one particle and its grad-h correction.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Smoothed {
    /// `U_i = sum_j m_j u_j W_ij(h_i)`, so that `P_i = (gamma - 1) U_i`.
    pub energy: f64,
    /// `A_i = h_i (dU_i/dh_i) / (d rho_i Omega_i)`, of the dimension of u.
    pub correction: f64,
}

// U_i = sum_j m_j u_j W_ij(h_i),  dU_i/dh_i = sum_j m_j u_j dW_ij/dh_i      (H13)
// A_i = h_i (dU_i/dh_i) / (d rho_i Omega_i)     (H13's f_ij with h tied to rho, see above)
/// `U_i` and `A_i` of particle i over the candidate neighbours `js` (i itself among them) at
/// the distances and with the masses of `cache` (`(r_j, m_j)` of each, in the same order), at
/// support radius `h`, density `rho` and grad-h term `omega`.
#[inline(always)]
pub fn smoothed_energy<K: Kernel, const D: usize>(
    js: &[u32],
    cache: &[(f64, f64)],
    u: &[f64],
    (h, rho, omega): (f64, f64, f64),
) -> Smoothed {
    let (mut energy, mut denergy_dh) = (0.0, 0.0);
    for (&j, &(r, m_j)) in js.iter().zip(cache) {
        if r >= K::SUPPORT * h {
            continue;
        }
        let mu = m_j * u[j as usize];
        energy += mu * K::w::<D>(r, h);
        denergy_dh += mu * K::dw_dh::<D>(r, h);
    }
    Smoothed { energy, correction: h * denergy_dh / (D as f64 * rho * omega) }
}

// P_i = (gamma - 1) U_i   (H13)
/// The smoothed pressure.
#[inline(always)]
pub fn pressure(gamma: f64, s: Smoothed) -> f64 {
    (gamma - 1.0) * s.energy
}

// c_i = sqrt(gamma P_i / rho_i)   (as in SWIFT's PressureEnergy scheme)
/// The sound speed from the smoothed pressure and the density.
#[inline(always)]
pub fn sound_speed(gamma: f64, s: Smoothed, rho: f64) -> f64 {
    (gamma * pressure(gamma, s).max(0.0) / rho).sqrt()
}

// (gamma - 1)^2 m_j u_i u_j f_ij / P_i = (gamma - 1) m_j u_i (u_j - A_i) / U_i   (H13 eqs. 16-18)
/// Particle i's factors of its pressure terms: `scale = (gamma - 1) u_i / U_i` (zero where
/// `U_i` is: cold gas) and `A_i`, so that a pair costs no division.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairFactor {
    /// `(gamma - 1) u_i / U_i`.
    pub scale: f64,
    /// `A_i`.
    pub correction: f64,
}

impl PairFactor {
    /// The factors of a particle with energy `u_i` and smoothed energy `s`.
    #[inline(always)]
    pub fn of(gamma: f64, u_i: f64, s: Smoothed) -> Self {
        let scale = if s.energy > 0.0 { (gamma - 1.0) * u_i / s.energy } else { 0.0 };
        PairFactor { scale, correction: s.correction }
    }

    /// The pressure term of particle i in its pair with j (per unit m_j and kernel gradient),
    /// in place of density-energy SPH's `P_i / (Omega_i rho_i^2)`.
    #[inline(always)]
    pub fn term(self, u_j: f64) -> f64 {
        self.scale * (u_j - self.correction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;
    use crate::tree::KdTree;

    fn line(n: usize) -> KdTree<1> {
        let pts: Vec<[f64; 1]> = (0..n).map(|k| [k as f64 * 0.1]).collect();
        KdTree::new(&pts, None, 4).unwrap()
    }

    #[test]
    fn uniform_energy_gives_density_energy_sph() {
        // U = u rho and A = u (Omega - 1) / Omega, so the pair term is P / (Omega rho^2)
        let tree = line(41);
        let n = tree.len();
        let (mass, u) = (vec![0.1; n], vec![2.5; n]);
        let i = (0..n).find(|&k| (tree.points()[k][0] - 2.0).abs() < 1e-9).unwrap();
        let js: Vec<u32> = (0..n as u32).collect();
        let h = 0.37;
        let cache: Vec<(f64, f64)> = js
            .iter()
            .map(|&j| {
                ((tree.points()[i][0] - tree.points()[j as usize][0]).abs(), mass[j as usize])
            })
            .collect();
        let (mut rho, mut drho) = (0.0, 0.0);
        for &(r, m) in &cache {
            rho += m * CubicSpline::w::<1>(r, h);
            drho += m * CubicSpline::dw_dh::<1>(r, h);
        }
        let omega = 1.0 + h * drho / rho;
        let s = smoothed_energy::<CubicSpline, 1>(&js, &cache, &u, (h, rho, omega));
        assert!((s.energy - 2.5 * rho).abs() < 1e-13 * s.energy);
        let gamma = 5.0 / 3.0;
        let de = (gamma - 1.0) * rho * 2.5 / (omega * rho * rho);
        let pe = PairFactor::of(gamma, 2.5, s).term(2.5);
        assert!((pe / de - 1.0).abs() < 1e-13, "{pe} vs {de}");
    }

    #[test]
    fn cold_gas_has_no_pressure_term() {
        assert_eq!(PairFactor::of(1.4, 0.0, Smoothed::default()).term(1.0), 0.0);
    }
}
