use super::*;

/// A uniform random periodic cube of `n` particles with random velocities and energies.
fn cube(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>) {
    let mut s = seed;
    let mut next = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
    let vel: Vec<[f64; 3]> = (0..n).map(|_| [next() - 0.5, next() - 0.5, next() - 0.5]).collect();
    let u: Vec<f64> = (0..n).map(|_| 1.0 + next()).collect();
    (pos, vel, u)
}

/// Periodic distance of x from the slab `lo <= x_0 < hi` of the unit box.
fn slab_distance(x: f64, lo: f64, hi: f64) -> f64 {
    if x >= lo && x < hi {
        return 0.0;
    }
    let d = (lo - x).rem_euclid(1.0).min((x - hi).rem_euclid(1.0));
    d.min(1.0 - d)
}

#[test]
fn domains_give_the_whole_sets_bits() {
    let n = 3000;
    let (pos, vel, u) = cube(n, 7);
    let mass = vec![1.0 / n as f64; n];
    let id: Vec<u32> = (0..n as u32).collect();
    let h0 = vec![0.15; n];
    let alpha = vec![0.5; n];
    let div0 = vec![0.0; n];
    for formulation in [Formulation::DensityEnergy, Formulation::PressureEnergy] {
        let opts = HydroOptions { formulation, ..HydroOptions::default() };
        let kernel = KernelKind::CubicSpline;
        let all = vec![true; n];
        let whole =
            Domain { pos: &pos, mass: &mass, id: &id, owned: &all, boxsize: Some([1.0; 3]) };
        let dw = density_pass(kernel, &opts, &whole, &vel, &u, &h0, &alpha, &div0, 0.01).unwrap();
        let fields = ForceFields {
            vel: &vel,
            u: &u,
            h: &dw.h,
            rho: &dw.rho,
            omega: &dw.omega,
            smoothed: &dw.smoothed,
            alpha: &dw.alpha,
            div_v: &dw.div_v,
            curl_v: &dw.curl_v,
        };
        let fw = force_pass(kernel, &opts, &whole, &fields).unwrap();
        // three slabs, each with the particles within 0.3 of it (in a shuffled order) as halo
        for (lo, hi) in [(0.0, 0.3), (0.3, 0.55), (0.55, 1.0)] {
            let mut members: Vec<usize> =
                (0..n).filter(|&i| slab_distance(pos[i][0], lo, hi) < 0.3).collect();
            members.reverse();
            let sub = |v: &[f64]| members.iter().map(|&i| v[i]).collect::<Vec<f64>>();
            let p: Vec<[f64; 3]> = members.iter().map(|&i| pos[i]).collect();
            let v: Vec<[f64; 3]> = members.iter().map(|&i| vel[i]).collect();
            let owned: Vec<bool> =
                members.iter().map(|&i| pos[i][0] >= lo && pos[i][0] < hi).collect();
            let ids: Vec<u32> = members.iter().map(|&i| i as u32).collect();
            let (m, uu) = (sub(&mass), sub(&u));
            let dom =
                Domain { pos: &p, mass: &m, id: &ids, owned: &owned, boxsize: Some([1.0; 3]) };
            let dd = density_pass(
                kernel,
                &opts,
                &dom,
                &v,
                &uu,
                &sub(&h0),
                &sub(&alpha),
                &sub(&div0),
                0.01,
            )
            .unwrap();
            // the force pass needs the halo's densities: take them from the whole set
            let (h, rho, omega) = (sub(&dw.h), sub(&dw.rho), sub(&dw.omega));
            let (al, dv, cv) = (sub(&dw.alpha), sub(&dw.div_v), sub(&dw.curl_v));
            let sm: Vec<Smoothed> = members.iter().map(|&i| dw.smoothed[i]).collect();
            let ff = ForceFields {
                vel: &v,
                u: &uu,
                h: &h,
                rho: &rho,
                omega: &omega,
                smoothed: &sm,
                alpha: &al,
                div_v: &dv,
                curl_v: &cv,
            };
            let fd = force_pass(kernel, &opts, &dom, &ff).unwrap();
            let mut checked = 0;
            for (k, &i) in members.iter().enumerate() {
                if !owned[k] {
                    continue;
                }
                checked += 1;
                let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
                assert!(same(dd.h[k], dw.h[i]) && same(dd.rho[k], dw.rho[i]), "h, rho of {i}");
                assert!(same(dd.div_v[k], dw.div_v[i]) && same(dd.curl_v[k], dw.curl_v[i]));
                assert!(same(dd.alpha[k], dw.alpha[i]) && same(dd.omega[k], dw.omega[i]));
                assert!(same(dd.smoothed[k].energy, dw.smoothed[i].energy));
                assert!((0..3).all(|a| same(fd.acc[k][a], fw.acc[i][a])), "acc of {i}");
                assert!(same(fd.dudt[k], fw.dudt[i]) && same(fd.v_sig[k], fw.v_sig[i]));
            }
            assert!(checked > n / 5, "slab [{lo}, {hi}) owns {checked}");
        }
    }
}

#[test]
fn a_missing_neighbour_changes_the_bits() {
    // the test above can fail: drop one neighbour of an owned particle and its density moves
    let n = 500;
    let (pos, vel, u) = cube(n, 3);
    let mass = vec![1.0 / n as f64; n];
    let id: Vec<u32> = (0..n as u32).collect();
    let h0 = vec![0.3; n];
    let (alpha, div0) = (vec![0.0; n], vec![0.0; n]);
    let opts = HydroOptions::default();
    let all = vec![true; n];
    let whole = Domain { pos: &pos, mass: &mass, id: &id, owned: &all, boxsize: Some([1.0; 3]) };
    let kernel = KernelKind::CubicSpline;
    let dw = density_pass(kernel, &opts, &whole, &vel, &u, &h0, &alpha, &div0, 0.0).unwrap();
    let keep: Vec<usize> = (1..n).collect();
    let p: Vec<[f64; 3]> = keep.iter().map(|&i| pos[i]).collect();
    let v: Vec<[f64; 3]> = keep.iter().map(|&i| vel[i]).collect();
    let sub = |x: &[f64]| keep.iter().map(|&i| x[i]).collect::<Vec<f64>>();
    let ids: Vec<u32> = keep.iter().map(|&i| i as u32).collect();
    let m = sub(&mass);
    let owned = vec![true; keep.len()];
    let dom = Domain { pos: &p, mass: &m, id: &ids, owned: &owned, boxsize: Some([1.0; 3]) };
    let dd =
        density_pass(kernel, &opts, &dom, &v, &sub(&u), &sub(&h0), &sub(&alpha), &sub(&div0), 0.0)
            .unwrap();
    let moved = keep.iter().enumerate().filter(|&(k, &i)| dd.rho[k] != dw.rho[i]).count();
    assert!(moved > 0);
}
