//! Density-energy (or, as an option, pressure-energy) SPH hydrodynamics with variable smoothing lengths (grad-h terms), artificial
//! viscosity with a time-dependent switch and the Balsara limiter, and artificial conductivity.
//!
//! Sources: Springel & Hernquist (2002, MNRAS 333, 649); Price (2012, JCP 231, 759), "P12";
//! Monaghan (1997, JCP 136, 298); Morris & Monaghan (1997, JCP 136, 41); Cullen & Dehnen (2010,
//! MNRAS 408, 669); Borrow et al. (2022, MNRAS 511, 2367), "SPHENIX"; Balsara (1995,
//! JCP 121, 357); Price (2008, JCP 227, 10040).
//!
//! Conventions: `h` is the support radius (so `h_M = h / 2` in Monaghan's and Phantom's
//! convention, where the Courant factor and the switch's decay length are defined); pair
//! quantities use `dx = x_i - x_j`, `v_ij = v_i - v_j`, `rhat = dx / r`, and the kernel
//! gradient `grad_i W_ij(h) = F(r, h) rhat` with `F = dW/dr <= 0`.

pub mod density;
pub mod derived;
pub mod exchange;
pub mod force;
pub mod pressure_energy;
pub mod viscosity;

#[cfg(test)]
mod tests;

use crate::error::{Result, SphError};

/// How the viscosity parameter alpha of each particle is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Switch {
    /// Cullen & Dehnen (2010): alpha rises at once to a target set by the rate at which the
    /// flow converges faster (d(div v)/dt < 0), and decays to it otherwise (the default).
    CullenDehnen,
    /// Morris & Monaghan (1997): d alpha/dt grows with -div v and decays to alpha_min.
    MorrisMonaghan,
    /// alpha = alpha_max everywhere, always.
    Constant,
}

impl Switch {
    /// The switch of a name: `cullen_dehnen`, `morris_monaghan` or `constant`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "cullen_dehnen" => Ok(Switch::CullenDehnen),
            "morris_monaghan" => Ok(Switch::MorrisMonaghan),
            "constant" => Ok(Switch::Constant),
            other => Err(SphError::invalid(
                "switch",
                format!(
                    "must be \"cullen_dehnen\", \"morris_monaghan\" or \"constant\", got {other:?}"
                ),
            )),
        }
    }

    /// The name of the switch.
    pub fn name(self) -> &'static str {
        match self {
            Switch::CullenDehnen => "cullen_dehnen",
            Switch::MorrisMonaghan => "morris_monaghan",
            Switch::Constant => "constant",
        }
    }
}

/// Which quantity the kernel smooths into the pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// `P_i = (gamma - 1) rho_i u_i` from the SPH density (Springel & Hernquist 2002; the
    /// default).
    DensityEnergy,
    /// `P_i = (gamma - 1) sum_j m_j u_j W_ij`, smooth across contacts (Hopkins 2013).
    PressureEnergy,
}

impl Formulation {
    /// The formulation of a name: `density_energy` or `pressure_energy`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "density_energy" => Ok(Formulation::DensityEnergy),
            "pressure_energy" => Ok(Formulation::PressureEnergy),
            other => Err(SphError::invalid(
                "formulation",
                format!("must be \"density_energy\" or \"pressure_energy\", got {other:?}"),
            )),
        }
    }

    /// The name of the formulation.
    pub fn name(self) -> &'static str {
        match self {
            Formulation::DensityEnergy => "density_energy",
            Formulation::PressureEnergy => "pressure_energy",
        }
    }
}

/// Scheme options; each default is declared once, here, beside its documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydroOptions {
    /// Adiabatic index of the ideal gas (default 5/3).
    pub gamma: f64,
    /// Density-energy (default) or pressure-energy SPH.
    pub formulation: Formulation,
    /// `h = eta (m / rho)^(1/d)` with h the support radius (default 2.4: 58 neighbours in 3D).
    pub eta: f64,
    /// Relative tolerance of the h-rho iteration (default 1e-6).
    pub h_tol: f64,
    /// Viscosity parameter floor of the switch (default 0; Morris & Monaghan's switch needs a
    /// floor, 0.1 in their paper).
    pub alpha_min: f64,
    /// Viscosity parameter ceiling of the switch (default 1).
    pub alpha_max: f64,
    /// `beta` of the signal velocity `v_sig = (c_i + c_j)/2 - beta w_ij` (default 2, P12 eq. 103).
    pub beta: f64,
    /// Decay constant sigma of the switch, `tau = h_M / (sigma c)` (default 0.1, M&M 1997;
    /// Price et al. 2018 for Cullen & Dehnen's).
    pub switch_decay: f64,
    /// The viscosity switch (default Cullen & Dehnen).
    pub switch: Switch,
    /// Whether the Balsara (1995) limiter multiplies the viscosity (default true).
    pub balsara: bool,
    /// Artificial conductivity parameter `alpha_u` (default 1; 0 turns it off; Price 2008).
    pub alpha_u: f64,
    /// Whether the conduction signal speed adds the pair's approach speed `|v_ij . rhat|` to
    /// the pressure term (default true: it lets the conduction smooth the contacts of shear
    /// flows, Kelvin-Helmholtz M/M_linear 0.79 -> 0.84 at t = 0.6, n = 128).
    pub conduction_velocity: bool,
    /// Whether the conductivity is turned down where the viscosity is high,
    /// `alpha_u (1 - alpha_ij / alpha_max)` (default true; SPHENIX's limiter, per pair).
    pub conduction_limiter: bool,
    /// Courant factor, `dt = C h_M / v_sig` (default 0.3).
    pub courant: f64,
    /// Force factor, `dt = C_f sqrt(h_M / |a|)` (default 0.25).
    pub force_factor: f64,
    /// Energy factor, `dt = C_u (u + eps u_mean) / |du/dt|` (default 0.1; 0 turns the
    /// criterion off).
    pub energy_factor: f64,
    /// `eps` of the energy criterion: gas colder than `eps` times the mean u is not held to
    /// small relative changes (default 0.03).
    pub energy_floor: f64,
    /// Re-evaluate the forces while the predicted v or u was off by more than this fraction
    /// (of the largest signal speed, or of u) (default 1e-3).
    pub corrector_tol: f64,
    /// At most this many force re-evaluations per step (default 0: off).
    pub corrector_iterations: u32,
    /// Individual (block) time steps instead of one global step (default false).
    pub individual: bool,
    /// Longest step of individual time steps (default infinite: the time to the next output).
    pub dt_max: f64,
    /// Individual time steps with internal-energy kicks: the particles with
    /// `u > hot_bin_factor * u_mean` share one time bin, the deepest that any of them needs
    /// (default 0.3; 0 turns it off, leaving them the limiter's factor 4 between neighbours).
    /// Total-energy kicks do not need it (their pairwise exchange conserves the energy).
    pub hot_bin_factor: f64,
    /// Kick the total energy `e = u + v^2 / 2` with `de/dt = du/dt + v . a` (Monaghan 1997,
    /// J. Comput. Phys. 136, 298) and set `u = e - v^2 / 2`, instead of kicking u with du/dt
    /// (default false). The pair terms of `de/dt` cancel exactly, so with global steps the
    /// total energy is conserved to round-off; u absorbs the leapfrog's kinetic-energy error.
    /// With individual steps, e changes only through the pairwise exchange of
    /// [`exchange`]: each pair's energy is integrated once, whatever the two bins, so the
    /// total energy is conserved to round-off there too (and the hot bin is not needed).
    pub total_energy: bool,
    /// Sum every particle's neighbours in the order of their ids (the caller's order), and the
    /// energy criterion's mean u exactly: results independent of the tree, bit for bit those of
    /// a decomposed run (`sphkit.mpi`) on any number of ranks.
    pub ordered_sums: bool,
}

impl Default for HydroOptions {
    fn default() -> Self {
        HydroOptions {
            gamma: 5.0 / 3.0,
            formulation: Formulation::DensityEnergy,
            eta: 2.4,
            h_tol: 1e-6,
            alpha_min: 0.0,
            alpha_max: 1.0,
            beta: 2.0,
            switch_decay: 0.1,
            switch: Switch::CullenDehnen,
            balsara: true,
            alpha_u: 1.0,
            conduction_velocity: true,
            conduction_limiter: true,
            courant: 0.3,
            force_factor: 0.25,
            energy_factor: 0.1,
            energy_floor: 0.03,
            corrector_tol: 1e-3,
            corrector_iterations: 0,
            individual: false,
            dt_max: f64::INFINITY,
            hot_bin_factor: 0.3,
            total_energy: false,
            ordered_sums: false,
        }
    }
}

impl HydroOptions {
    /// Check every option; errors name the option.
    pub fn check(&self) -> Result<()> {
        let positive = [
            ("gamma", self.gamma - 1.0),
            ("eta", self.eta),
            ("h_tol", self.h_tol),
            ("courant", self.courant),
            ("force_factor", self.force_factor),
            ("switch_decay", self.switch_decay),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                let shown = if name == "gamma" { self.gamma } else { v };
                let want = if name == "gamma" { "> 1" } else { "> 0" };
                return Err(SphError::invalid(
                    name,
                    format!("must be finite and {want}, got {shown}"),
                ));
            }
        }
        for (name, v) in [
            ("alpha_min", self.alpha_min),
            ("alpha_max", self.alpha_max),
            ("beta", self.beta),
            ("alpha_u", self.alpha_u),
            ("hot_bin_factor", self.hot_bin_factor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SphError::invalid(name, format!("must be finite and >= 0, got {v}")));
            }
        }
        if self.dt_max.is_nan() || self.dt_max <= 0.0 {
            return Err(SphError::invalid("dt_max", format!("must be > 0, got {}", self.dt_max)));
        }
        if self.alpha_min > self.alpha_max {
            return Err(SphError::invalid("alpha_min", "must not exceed alpha_max"));
        }
        if self.courant > 1.0 {
            return Err(SphError::invalid(
                "courant",
                format!("must be <= 1, got {}", self.courant),
            ));
        }
        Ok(())
    }
}
