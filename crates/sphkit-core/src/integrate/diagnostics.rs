//! Conserved quantities (mass, momentum, kinetic and internal energy) and the wall-clock split
//! of the steps.

use super::Simulation;

/// Conserved quantities at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// Time.
    pub time: f64,
    /// Total mass.
    pub mass: f64,
    /// Total linear momentum (x, y, z; unused axes 0).
    pub momentum: [f64; 3],
    /// Kinetic energy.
    pub kinetic: f64,
    /// Internal energy.
    pub internal: f64,
}

/// Wall-clock seconds spent in each part of the steps so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// Tree builds and reordering.
    pub tree: f64,
    /// Density loops (h-rho iteration, div v, curl v).
    pub density: f64,
    /// Force loops.
    pub force: f64,
    /// Kicks, drifts, equation of state, time steps, diagnostics.
    pub integrate: f64,
}

impl<const D: usize> Simulation<D> {
    /// Mass, momentum and energies now.
    pub fn diagnostics(&self) -> Diagnostics {
        let mut momentum = [0.0; 3];
        let (mut mass, mut kinetic, mut internal) = (0.0, 0.0, 0.0);
        for i in 0..self.pos.len() {
            let m = self.mass[i];
            mass += m;
            let mut v2 = 0.0;
            for a in 0..D {
                momentum[a] += m * self.vel[i][a];
                v2 += self.vel[i][a] * self.vel[i][a];
            }
            kinetic += 0.5 * m * v2;
            internal += m * self.u[i];
        }
        Diagnostics { time: self.time, mass, momentum, kinetic, internal }
    }
}
