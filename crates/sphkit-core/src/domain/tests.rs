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
        let dw = density_pass(kernel, &opts, &whole, &vel, &u, &h0, &alpha, &div0, &vec![0.01; n])
            .unwrap();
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
        let fw = force_pass(kernel, &opts, &whole, &fields, None).unwrap();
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
                &vec![0.01; members.len()],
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
            let fd = force_pass(kernel, &opts, &dom, &ff, None).unwrap();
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
    let dw =
        density_pass(kernel, &opts, &whole, &vel, &u, &h0, &alpha, &div0, &vec![0.0; n]).unwrap();
    let keep: Vec<usize> = (1..n).collect();
    let p: Vec<[f64; 3]> = keep.iter().map(|&i| pos[i]).collect();
    let v: Vec<[f64; 3]> = keep.iter().map(|&i| vel[i]).collect();
    let sub = |x: &[f64]| keep.iter().map(|&i| x[i]).collect::<Vec<f64>>();
    let ids: Vec<u32> = keep.iter().map(|&i| i as u32).collect();
    let m = sub(&mass);
    let owned = vec![true; keep.len()];
    let dom = Domain { pos: &p, mass: &m, id: &ids, owned: &owned, boxsize: Some([1.0; 3]) };
    let dd = density_pass(
        kernel,
        &opts,
        &dom,
        &v,
        &sub(&u),
        &sub(&h0),
        &sub(&alpha),
        &sub(&div0),
        &sub(&div0),
    )
    .unwrap();
    let moved = keep.iter().enumerate().filter(|&(k, &i)| dd.rho[k] != dw.rho[i]).count();
    assert!(moved > 0);
}

/// Individual time steps: the force pass's limiter requests, deepest bins, exchange and ledger,
/// and the limiter's walk, on three slabs, equal the whole set's once each slab's requests and
/// entries reach the particles' owners (largest request; entries sorted by giver id).
#[test]
fn domains_give_the_whole_sets_bins_and_exchange() {
    let n = 2000;
    let (pos, vel, u) = cube(n, 11);
    let mass: Vec<f64> = (0..n).map(|i| (1.0 + (i % 7) as f64 * 0.1) / n as f64).collect();
    let id: Vec<u32> = (0..n as u32).collect();
    let h = vec![0.17; n];
    let opts = HydroOptions { total_energy: true, ..HydroOptions::default() };
    let kernel = KernelKind::CubicSpline;
    let all = vec![true; n];
    let whole = Domain { pos: &pos, mass: &mass, id: &id, owned: &all, boxsize: Some([1.0; 3]) };
    let dw = density_pass(kernel, &opts, &whole, &vel, &u, &h, &vec![0.5; n], &vec![0.0; n], &h)
        .unwrap();
    let bins: Vec<u8> = (0..n).map(|i| 3 + (i * 7 % 5) as u8).collect();
    let evaluated: Vec<bool> = (0..n).map(|i| i % 3 == 0).collect();
    let last: Vec<f64> = (0..n).map(|i| 0.01 * (i % 4) as f64).collect();
    let fields_of = |idx: &[usize]| {
        let s = |v: &[f64]| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        (
            idx.iter().map(|&i| vel[i]).collect::<Vec<_>>(),
            [s(&u), s(&dw.h), s(&dw.rho), s(&dw.omega), s(&dw.alpha), s(&dw.div_v), s(&dw.curl_v)],
            idx.iter().map(|&i| dw.smoothed[i]).collect::<Vec<_>>(),
        )
    };
    let pass = |idx: &[usize], owned: &[bool]| {
        let p: Vec<[f64; 3]> = idx.iter().map(|&i| pos[i]).collect();
        let m: Vec<f64> = idx.iter().map(|&i| mass[i]).collect();
        let ids: Vec<u32> = idx.iter().map(|&i| i as u32).collect();
        let (v, [uu, hh, rho, omega, al, dv, cv], sm) = fields_of(idx);
        let dom = Domain { pos: &p, mass: &m, id: &ids, owned, boxsize: Some([1.0; 3]) };
        let ff = ForceFields {
            vel: &v,
            u: &uu,
            h: &hh,
            rho: &rho,
            omega: &omega,
            smoothed: &sm,
            alpha: &al,
            div_v: &dv,
            curl_v: &cv,
        };
        let b: Vec<u8> = idx.iter().map(|&i| bins[i]).collect();
        let e: Vec<bool> = idx.iter().map(|&i| evaluated[i]).collect();
        let l: Vec<f64> = idx.iter().map(|&i| last[i]).collect();
        let bf = BinFields { bins: &b, evaluated: &e, last: Some(&l), now: 0.05, hot: None };
        let f = force_pass(kernel, &opts, &dom, &ff, Some(&bf)).unwrap();
        let walk = blocks::limit_pass(kernel, &dom, &hh, &b, None).unwrap();
        let walk = (walk.deepest, walk.need);
        (f, walk)
    };
    let everyone: Vec<usize> = (0..n).collect();
    let (fw, (deep_w, need_w)) = pass(&everyone, &evaluated);
    let all_owned = vec![true; n];
    let (_, (walk_deep_w, walk_need_w)) = pass(&everyone, &all_owned);
    // whole set: entries by receiver, then giver
    let sorted = |mut l: Vec<(u32, u32, f64)>| {
        l.sort_by_key(|&(j, i, _)| (j, i));
        l
    };
    let ledger_w = sorted(fw.ledger.clone());
    assert!(ledger_w.len() > n, "{} ledger entries", ledger_w.len());
    let (mut need, mut walk_need) = (vec![0u8; n], vec![0u8; n]);
    let mut ledger = Vec::new();
    for (lo, hi) in [(0.0, 0.3), (0.3, 0.55), (0.55, 1.0)] {
        let mut idx: Vec<usize> =
            (0..n).filter(|&i| slab_distance(pos[i][0], lo, hi) < 0.36).collect();
        idx.reverse();
        let mine: Vec<bool> = idx.iter().map(|&i| pos[i][0] >= lo && pos[i][0] < hi).collect();
        let computed: Vec<bool> = idx.iter().zip(&mine).map(|(&i, &m)| m && evaluated[i]).collect();
        let (fd, (deep, _)) = pass(&idx, &computed);
        let (_, (walk_deep, walk_asked)) = pass(&idx, &mine);
        for (k, &i) in idx.iter().enumerate() {
            need[i] = need[i].max(fd.need[k]);
            walk_need[i] = walk_need[i].max(walk_asked[k]);
            if computed[k] {
                let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
                assert!((0..3).all(|a| same(fd.acc[k][a], fw.acc[i][a])), "acc of {i}");
                assert!(same(fd.exchange[k], fw.exchange[i]), "exchange of {i}");
                assert_eq!(fd.deepest[k], fw.deepest[i]);
                assert_eq!(deep[k], deep_w[i]);
            }
            if mine[k] {
                assert_eq!(walk_deep[k], walk_deep_w[i], "walk deepest of {i}");
            }
        }
        ledger.extend(fd.ledger.iter().map(|&(j, giver, de)| (idx[j as usize] as u32, giver, de)));
    }
    let ledger = sorted(ledger);
    assert_eq!(ledger.len(), ledger_w.len());
    assert!(ledger
        .iter()
        .zip(&ledger_w)
        .all(|(a, b)| a.0 == b.0 && a.1 == b.1 && a.2.to_bits() == b.2.to_bits()));
    let differ = |a: &[u8], b: &[u8]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert_eq!(differ(&need, &fw.need), 0, "force pass requests");
    assert_eq!(differ(&walk_need, &walk_need_w), 0, "walk requests");
    // the walk reaches only each particle's own support: fewer requests than the force pass
    assert!(differ(&need_w, &fw.need) > 0);
    assert!(need.iter().any(|&k| k > 0) && walk_need.iter().any(|&k| k > 0));
}
