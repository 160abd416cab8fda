//! The density and force loops restricted to active particles (as individual time steps use
//! them) give exactly the full loops' results for those particles; pressure-energy SPH
//! conserves momentum and energy pair by pair and is density-energy SPH where u is uniform.

use super::density::density_loop;
use super::force::{force_loop, ForceInput};
use super::pressure_energy::Smoothed;
use super::{Formulation, HydroOptions};
use crate::kernel::{CubicSpline, Kernel};
use crate::smoothing::{initial_guess, HRhoOptions};
use crate::tree::KdTree;

fn cloud(n: usize) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut s = 7u64;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pos = (0..n).map(|_| [next(), next(), next()]).collect();
    let vel = (0..n).map(|_| [next() - 0.5, next() - 0.5, next() - 0.5]).collect();
    (pos, vel)
}

#[test]
fn active_subsets_equal_the_full_loops() {
    let n = 3000;
    let (pos, vel_caller) = cloud(n);
    let tree = KdTree::new(&pos, Some([1.0; 3]), 16).unwrap();
    let vel: Vec<[f64; 3]> = tree.permutation().iter().map(|&p| vel_caller[p as usize]).collect();
    let mass = vec![1.0 / n as f64; n];
    let opts = HRhoOptions { eta: 2.0, tol: 1e-8, max_iter: 100 };
    let h0 = initial_guess(&tree, opts.eta, CubicSpline::SUPPORT).unwrap();
    let active: Vec<bool> = (0..n).map(|i| i % 7 == 0 || (500..520).contains(&i)).collect();
    let full = density_loop::<CubicSpline, 3>(&tree, &mass, &vel, None, &h0, &opts, None, None);
    let part =
        density_loop::<CubicSpline, 3>(&tree, &mass, &vel, None, &h0, &opts, Some(&active), None);
    for i in 0..n {
        if active[i] {
            assert_eq!(part[i].rho, full[i].rho, "rho {i}");
            assert_eq!(part[i].h, full[i].h, "h {i}");
            assert_eq!(part[i].div_v, full[i].div_v, "div v {i}");
        } else {
            assert_eq!(part[i].rho, 0.0);
        }
    }
    let h: Vec<f64> = full.iter().map(|d| d.h).collect();
    let rho: Vec<f64> = full.iter().map(|d| d.rho).collect();
    let omega: Vec<f64> = full.iter().map(|d| d.omega).collect();
    let u = vec![1.0; n];
    let pressure: Vec<f64> = rho.iter().map(|r| (2.0 / 3.0) * r).collect();
    let sound = vec![(10.0f64 / 9.0).sqrt(); n];
    let alpha = vec![0.5; n];
    let input = ForceInput {
        mass: &mass,
        vel: &vel,
        u: &u,
        h: &h,
        rho: &rho,
        omega: &omega,
        pressure: &pressure,
        smoothed: None,
        sound: &sound,
        alpha: &alpha,
    };
    let reach = tree.node_max(&h);
    let o = HydroOptions::default();
    let full = force_loop::<CubicSpline, 3>(&tree, &input, &o, &reach, None, None, None, None).0;
    let part =
        force_loop::<CubicSpline, 3>(&tree, &input, &o, &reach, Some(&active), None, None, None).0;
    for i in 0..n {
        if active[i] {
            assert_eq!(part[i].acc, full[i].acc, "acc {i}");
            assert_eq!(part[i].dudt, full[i].dudt, "dudt {i}");
            assert_eq!(part[i].v_sig, full[i].v_sig, "v_sig {i}");
        } else {
            assert_eq!(part[i].acc, [0.0; 3]);
        }
    }
}

/// Masses, velocities, accelerations and du/dt of the cloud's force loop.
struct CloudForces {
    mass: Vec<f64>,
    vel: Vec<[f64; 3]>,
    acc: Vec<[f64; 3]>,
    dudt: Vec<f64>,
}

/// The force loop of the cloud with energies `u`: pressure-energy SPH (`pe`) or density-energy.
fn cloud_forces(u_caller: &[f64], pe: bool) -> CloudForces {
    let n = u_caller.len();
    let (pos, vel_caller) = cloud(n);
    let tree = KdTree::new(&pos, Some([1.0; 3]), 16).unwrap();
    let perm = tree.permutation();
    let vel: Vec<[f64; 3]> = perm.iter().map(|&p| vel_caller[p as usize]).collect();
    let u: Vec<f64> = perm.iter().map(|&p| u_caller[p as usize]).collect();
    let mass: Vec<f64> = (0..n).map(|i| (1.0 + (i % 3) as f64) / n as f64).collect();
    let hopts = HRhoOptions { eta: 2.0, tol: 1e-10, max_iter: 100 };
    let h0 = initial_guess(&tree, hopts.eta, CubicSpline::SUPPORT).unwrap();
    let dens =
        density_loop::<CubicSpline, 3>(&tree, &mass, &vel, Some(&u), &h0, &hopts, None, None);
    let gamma = 5.0 / 3.0;
    let h: Vec<f64> = dens.iter().map(|d| d.h).collect();
    let rho: Vec<f64> = dens.iter().map(|d| d.rho).collect();
    let omega: Vec<f64> = dens.iter().map(|d| d.omega).collect();
    let smoothed: Vec<Smoothed> = dens.iter().map(|d| d.smoothed).collect();
    let pressure: Vec<f64> = if pe {
        smoothed.iter().map(|s| (gamma - 1.0) * s.energy).collect()
    } else {
        rho.iter().zip(&u).map(|(r, u)| (gamma - 1.0) * r * u).collect()
    };
    let sound: Vec<f64> = pressure.iter().zip(&rho).map(|(p, r)| (gamma * p / r).sqrt()).collect();
    let alpha = vec![0.5; n];
    let input = ForceInput {
        mass: &mass,
        vel: &vel,
        u: &u,
        h: &h,
        rho: &rho,
        omega: &omega,
        pressure: &pressure,
        smoothed: pe.then_some(&smoothed[..]),
        sound: &sound,
        alpha: &alpha,
    };
    let o = HydroOptions {
        formulation: if pe { Formulation::PressureEnergy } else { Formulation::DensityEnergy },
        ..HydroOptions::default()
    };
    let reach = tree.node_max(&h);
    let f = force_loop::<CubicSpline, 3>(&tree, &input, &o, &reach, None, None, None, None).0;
    let acc = f.iter().map(|f| f.acc).collect();
    let dudt = f.iter().map(|f| f.dudt).collect();
    CloudForces { mass, vel, acc, dudt }
}

#[test]
fn pressure_energy_conserves_momentum_and_energy() {
    let n = 2000;
    // a hot blob, a contact and a smooth background: u from 0.1 to 50
    let u: Vec<f64> =
        (0..n).map(|i| if i % 97 == 0 { 50.0 } else { 0.1 + (i % 5) as f64 }).collect();
    let CloudForces { mass, vel, acc, dudt } = cloud_forces(&u, true);
    let (mut p, mut scale) = ([0.0f64; 3], 0.0f64);
    let (mut de, mut de_scale) = (0.0f64, 0.0f64);
    for i in 0..n {
        let mut va = 0.0;
        for a in 0..3 {
            p[a] += mass[i] * acc[i][a];
            scale += (mass[i] * acc[i][a]).abs();
            va += vel[i][a] * acc[i][a];
        }
        // d/dt sum_i m_i (v_i^2 / 2 + u_i) = sum_i m_i (v_i . a_i + du_i/dt)
        de += mass[i] * (va + dudt[i]);
        de_scale += mass[i] * (va.abs() + dudt[i].abs());
    }
    let dp = p.iter().map(|x| x.abs()).fold(0.0, f64::max) / scale;
    assert!(dp < 1e-14, "momentum {dp:e}");
    assert!((de / de_scale).abs() < 1e-13, "energy {:e}", de / de_scale);
}

#[test]
fn pressure_energy_is_density_energy_for_uniform_u() {
    let u = vec![2.0; 1500];
    let (pe, de) = (cloud_forces(&u, true), cloud_forces(&u, false));
    let (acc_pe, dudt_pe, acc_de, dudt_de) = (pe.acc, pe.dudt, de.acc, de.dudt);
    let worst = (0..u.len())
        .map(|i| {
            let scale = acc_de[i].iter().map(|a| a.abs()).sum::<f64>() + 1e-300;
            let da = (0..3).map(|a| (acc_pe[i][a] - acc_de[i][a]).abs()).sum::<f64>() / scale;
            da.max((dudt_pe[i] - dudt_de[i]).abs() / (dudt_de[i].abs() + 1e-300))
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-10, "largest relative difference {worst:e}");
}
