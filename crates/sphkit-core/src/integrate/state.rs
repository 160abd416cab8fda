//! The whole state of a [`Simulation`] as plain data, for restart files: every per-particle array
//! in the order the core holds it, and every counter, so that a restored simulation takes the
//! same steps, bit for bit, as the one that was saved.

use super::blocks::Blocks;
use super::{Diagnostics, Simulation, Timing};
use crate::error::{Result, SphError};
use crate::hydro::pressure_energy::Smoothed;
use crate::hydro::HydroOptions;
use crate::kernel::KernelKind;
use crate::space::{check_finite, Periodic};
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};

/// Everything a simulation holds between steps (the tree is rebuilt from `pos`).
#[derive(Debug, Clone, PartialEq)]
pub struct State<const D: usize> {
    /// Caller's index of each particle.
    pub id: Vec<u32>,
    /// Positions.
    pub pos: Vec<[f64; D]>,
    /// Velocities.
    pub vel: Vec<[f64; D]>,
    /// Accelerations.
    pub acc: Vec<[f64; D]>,
    /// Per-particle scalars, named as in [`State::SCALAR_FIELDS`].
    pub scalars: Vec<Vec<f64>>,
    /// Neighbour counts.
    pub neighbours: Vec<u32>,
    /// Current time.
    pub time: f64,
    /// Time step the next step will take.
    pub dt: f64,
    /// Steps taken.
    pub steps: u64,
    /// Particle updates so far.
    pub updates: u64,
    /// Conserved quantities of every step so far.
    pub log: Vec<Diagnostics>,
    /// Time split of the steps so far.
    pub timing: Timing,
    /// Individual time steps: bins, step ends, predictions, the segment.
    pub blocks: Blocks<D>,
}

impl<const D: usize> State<D> {
    /// Names of the per-particle scalar arrays, in the order of [`State::scalars`].
    pub const SCALAR_FIELDS: [&'static str; 16] = [
        "mass",
        "u",
        "h",
        "alpha",
        "rho",
        "omega",
        "pressure",
        "sound",
        "div_v",
        "curl_v",
        "dudt",
        "dalpha",
        "v_sig",
        "smoothed_energy",
        "smoothed_correction",
        "dedt",
    ];

    /// Fields of [`State::SCALAR_FIELDS`] that restart files written before them lack (they
    /// are zero there: those files are density-energy runs with internal-energy kicks, which do
    /// not use them).
    pub const LATER_FIELDS: [&'static str; 3] = ["smoothed_energy", "smoothed_correction", "dedt"];
}

impl<const D: usize> Simulation<D> {
    /// A copy of the whole state.
    pub fn state(&self) -> State<D> {
        State {
            id: self.id.clone(),
            pos: self.pos.clone(),
            vel: self.vel.clone(),
            acc: self.acc.clone(),
            scalars: self.scalar_fields(),
            neighbours: self.neighbours.clone(),
            time: self.time,
            dt: self.dt,
            steps: self.steps,
            updates: self.updates,
            log: self.log.clone(),
            timing: self.timing,
            blocks: self.blocks.clone(),
        }
    }

    /// A simulation that continues from `state` exactly as the saved one would have: the arrays
    /// keep their order, and so does the tree over them.
    pub fn from_state(
        state: State<D>,
        kernel: KernelKind,
        opts: HydroOptions,
        boxsize: Option<[f64; D]>,
    ) -> Result<Self> {
        opts.check()?;
        let n = state.pos.len();
        let lengths = [
            ("id", state.id.len()),
            ("vel", state.vel.len()),
            ("acc", state.acc.len()),
            ("neighbours", state.neighbours.len()),
        ];
        let scalars = State::<D>::SCALAR_FIELDS.iter().zip(state.scalars.iter().map(Vec::len));
        if state.scalars.len() != State::<D>::SCALAR_FIELDS.len() {
            return Err(SphError::invalid("state", "wrong number of per-particle arrays"));
        }
        for (name, len) in lengths.into_iter().chain(scalars.map(|(n, l)| (*n, l))) {
            if len != n {
                return Err(SphError::invalid(name, format!("has {len} entries but pos has {n}")));
            }
        }
        let mut seen = vec![false; n];
        for &i in &state.id {
            if i as usize >= n || std::mem::replace(&mut seen[i as usize], true) {
                return Err(SphError::invalid("id", "must be a permutation of 0..n"));
            }
        }
        check_finite(&state.pos, "pos")?;
        let b = &state.blocks;
        let m = if b.running { n } else { b.bin.len() };
        for (name, len) in [
            ("ti_begin", b.ti_begin.len()),
            ("ti_end", b.ti_end.len()),
            ("bin", b.bin.len()),
            ("vel_pred", b.vel_pred.len()),
            ("u_pred", b.u_pred.len()),
        ] {
            if len != m {
                return Err(SphError::invalid(name, format!("has {len} entries, expected {m}")));
            }
        }
        let periodic = boxsize.map(Periodic::new).transpose()?;
        // the tree over the arrays in their order: node ranges depend on n only, so this is
        // the saved simulation's tree (rebuilt or refitted), with the same neighbour order
        let mut tree = KdTree::new(&state.pos, boxsize, DEFAULT_LEAFSIZE)?;
        tree.refit(&state.pos)?;
        let mut s = state.scalars.into_iter();
        let mut next = || s.next().unwrap_or_default();
        Ok(Simulation {
            kernel,
            opts,
            periodic,
            tree,
            id: state.id,
            pos: state.pos,
            vel: state.vel,
            mass: next(),
            u: next(),
            h: next(),
            alpha: next(),
            rho: next(),
            omega: next(),
            pressure: next(),
            sound: next(),
            div_v: next(),
            curl_v: next(),
            dudt: next(),
            dalpha: next(),
            v_sig: next(),
            smoothed: {
                let (energy, correction) = (next(), next());
                energy
                    .into_iter()
                    .zip(correction)
                    .map(|(energy, correction)| Smoothed { energy, correction })
                    .collect()
            },
            dedt: next(),
            neighbours: state.neighbours,
            acc: state.acc,
            time: state.time,
            dt: state.dt,
            steps: state.steps,
            updates: state.updates,
            log: state.log,
            timing: state.timing,
            blocks: state.blocks,
        })
    }

    /// Start the clock at `time` instead of 0 (a run continued from a snapshot); only before
    /// the first step.
    pub fn set_start_time(&mut self, time: f64) -> Result<()> {
        if self.steps > 0 || !time.is_finite() {
            return Err(SphError::invalid(
                "time",
                "the start time must be finite and set before the first step",
            ));
        }
        self.time = time;
        for d in &mut self.log {
            d.time = time;
        }
        Ok(())
    }

    /// Copies of the per-particle scalar arrays in the order of [`State::SCALAR_FIELDS`].
    fn scalar_fields(&self) -> Vec<Vec<f64>> {
        let plain: [&[f64]; 13] = [
            &self.mass,
            &self.u,
            &self.h,
            &self.alpha,
            &self.rho,
            &self.omega,
            &self.pressure,
            &self.sound,
            &self.div_v,
            &self.curl_v,
            &self.dudt,
            &self.dalpha,
            &self.v_sig,
        ];
        let mut fields: Vec<Vec<f64>> = plain.iter().map(|v| v.to_vec()).collect();
        fields.push(self.smoothed.iter().map(|s| s.energy).collect());
        fields.push(self.smoothed.iter().map(|s| s.correction).collect());
        fields.push(self.dedt.clone());
        fields
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::testing::lattice_2d;

    fn sedov_like() -> Simulation<2> {
        lattice_2d(12, |k, _| if k == 78 { 50.0 } else { 1e-3 }, HydroOptions::default())
    }

    #[test]
    fn restored_simulation_continues_bit_for_bit() {
        let mut a = sedov_like();
        for _ in 0..3 {
            a.step(f64::INFINITY).unwrap();
        }
        let saved = a.state();
        let mut b =
            Simulation::from_state(saved.clone(), a.kernel(), *a.options(), a.boxsize()).unwrap();
        assert_eq!(b.state(), saved);
        for _ in 0..4 {
            a.step(f64::INFINITY).unwrap();
            b.step(f64::INFINITY).unwrap();
        }
        let (sa, sb) = (a.state(), b.state());
        assert_eq!(sa.log, sb.log);
        assert_eq!(sa.pos, sb.pos);
        assert_eq!(sa.scalars, sb.scalars);
        assert_eq!(sa.steps, 7);
    }

    #[test]
    fn inconsistent_state_is_refused() {
        let a = sedov_like();
        let mut s = a.state();
        s.scalars[2].pop();
        let err = Simulation::from_state(s, a.kernel(), *a.options(), a.boxsize()).err().unwrap();
        assert!(err.to_string().contains('h'), "{err}");
        let mut s = a.state();
        s.id[0] = s.id[1];
        assert!(Simulation::from_state(s, a.kernel(), *a.options(), a.boxsize()).is_err());
    }
}
