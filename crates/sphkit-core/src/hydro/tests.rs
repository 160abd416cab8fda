//! The density and force loops restricted to active particles (as individual time steps use
//! them) give exactly the full loops' results for those particles.

use super::density::density_loop;
use super::force::{force_loop, ForceInput};
use super::HydroOptions;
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
    let full = density_loop::<CubicSpline, 3>(&tree, &mass, &vel, &h0, &opts, None);
    let part = density_loop::<CubicSpline, 3>(&tree, &mass, &vel, &h0, &opts, Some(&active));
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
        sound: &sound,
        alpha: &alpha,
    };
    let reach = tree.node_max(&h);
    let o = HydroOptions::default();
    let full = force_loop::<CubicSpline, 3>(&tree, &input, &o, &reach, None, None);
    let part = force_loop::<CubicSpline, 3>(&tree, &input, &o, &reach, Some(&active), None);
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
