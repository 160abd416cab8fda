//! Pairwise energy exchange for individual time steps with total-energy kicks: each pair's
//! share of de/dt is integrated over the time since either of the two was last evaluated, by
//! whichever is evaluated now, and the energy one particle gains the other loses.
//!
//! With individual steps, two neighbours in different time bins each integrate their
//! exchange of energy with their own step, and the two halves do not cancel (on the 3D Sedov
//! blast 3 % of the energy was lost that way). Here the pair's exchange is integrated once,
//! as meshless codes exchange fluxes between time bins (Hopkins 2015, MNRAS 450, 53,
//! Sec. 2.7): when particle i is evaluated at time t, each neighbour j's term `de_ij` of
//! de_i/dt covers the interval since the later of their last evaluations, `t - max(t_i, t_j)`;
//! an inactive j gets `-m_i de_ij dt / m_j` at once. Every moment of a pair's history is
//! counted exactly once, whatever the bins, so the total energy is conserved to round-off; the
//! time integration of the exchange is first order (the rate at the interval's end).

/// What the force loop needs for the exchange.
#[derive(Debug, Clone, Copy)]
pub struct Exchange<'a> {
    /// Time of each particle's last evaluation (the start of its current step).
    pub last: &'a [f64],
    /// The time of this evaluation.
    pub now: f64,
    /// Which particles are evaluated now, here or elsewhere (None: those the force loop
    /// computes). A decomposed run computes only its own active particles; an active halo
    /// copy is its owner's to book, so it gets no ledger entry here.
    pub evaluated: Option<&'a [bool]>,
}

impl Exchange<'_> {
    // dt_ij = t - max(t_i, t_j)
    /// The interval a pair is integrated over now, from its two particles' last evaluations
    /// (`last[i]`, `last[j]`).
    #[inline(always)]
    pub fn interval(&self, last_i: f64, last_j: f64) -> f64 {
        self.now - last_i.max(last_j)
    }
}

// de_ij/dt = du_ij/dt + v_i . a_ij, a_ij = -f_ij rhat: the pair's term of the total energy
// equation (Monaghan 1997, J. Comput. Phys. 136, 298)
/// Pair (i, j)'s term of de_i/dt from its terms of du_i/dt and of the acceleration
/// (`rinv = 1 / r`).
#[inline(always)]
pub fn pair_energy_rate<const D: usize>(
    dudt: f64,
    f: f64,
    v_i: &[f64; D],
    dx: &[f64; D],
    rinv: f64,
) -> f64 {
    let v_dx: f64 = (0..D).map(|a| v_i[a] * dx[a]).sum();
    dudt - f * v_dx * rinv
}

/// One energy given to a neighbour that is not evaluated: `j` receives `de` (per unit mass)
/// from the evaluated particle `i` (both tree positions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// The receiving (sleeping) particle.
    pub j: u32,
    /// The evaluated particle that gives it.
    pub i: u32,
    /// Energy per unit mass of j.
    pub de: f64,
}

/// The entries of one leaf, in the order of its evaluated particles and their neighbour visits.
pub type Ledger = Vec<Entry>;

/// Add the ledger's energies to `u`, in its order (the same sums for any thread count).
pub fn apply_ledger(u: &mut [f64], ledger: &[Ledger]) {
    for part in ledger {
        for e in part {
            u[e.j as usize] += e.de;
        }
    }
}

/// Add the ledger's energies to `u` in the order of the keys `(key_j, key_i)` (global ids): the
/// order a decomposed run uses, whatever the tree and the ranks (`sphkit.mpi` sorts the
/// entries it receives the same way).
pub fn apply_ledger_ordered(u: &mut [f64], ledger: &[Ledger], keys: &[u32]) {
    let mut all: Vec<(u64, f64, u32)> = ledger
        .iter()
        .flatten()
        .map(|e| ((keys[e.j as usize] as u64) << 32 | keys[e.i as usize] as u64, e.de, e.j))
        .collect();
    all.sort_unstable_by_key(|&(k, _, _)| k);
    for (_, de, j) in all {
        u[j as usize] += de;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_is_integrated_since_the_later_evaluation() {
        let last = [0.0, 0.25, 0.5];
        let x = Exchange { last: &last, now: 1.0, evaluated: None };
        assert_eq!(x.interval(last[0], last[1]), 0.75);
        assert_eq!(x.interval(last[1], last[0]), 0.75);
        assert_eq!(x.interval(last[0], last[2]), 0.5);
        let mut u = [1.0, 2.0, 3.0];
        let e = |j, i, de| Entry { j, i, de };
        let ledger = [vec![e(2, 1, 0.5)], vec![e(0, 1, -1.0), e(2, 0, 0.25)]];
        apply_ledger(&mut u, &ledger);
        assert_eq!(u, [0.0, 2.0, 3.75]);
        // key order: i = 2 (key 3), 3 (key 4), 1 (key 5) for j = 0; in leaf order the 1.0 is
        // lost against 1e16
        let ledger = [vec![e(0, 1, 1.0), e(0, 2, 1e16)], vec![e(0, 3, -1e16)]];
        let mut v = [0.0; 4];
        apply_ledger(&mut v, &ledger);
        assert_eq!(v[0], 0.0);
        let mut v = [0.0; 4];
        apply_ledger_ordered(&mut v, &ledger, &[0, 5, 3, 4]);
        assert_eq!(v[0], 1.0);
        // v_i . a_ij with a_ij = -f rhat: 2 * 3 * (-1.5) / r along x (r = 2), plus du/dt
        assert_eq!(pair_energy_rate(0.25, 1.5, &[2.0, 7.0], &[3.0, 0.0], 0.5), 0.25 - 4.5);
    }
}
