//! Kernel tests: normalisation by quadrature, derivatives by finite differences, support,
//! positivity, scaling, and the exact cubic-spline constants.

use super::*;
use std::f64::consts::PI;

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    let w = 2.0 / ((1.0 - x * x) * dp * dp);
                    return (x, w);
                }
            }
        })
        .collect()
}

/// Surface of the unit sphere in d dimensions: 2, 2 pi, 4 pi.
fn surface(dim: usize) -> f64 {
    [2.0, 2.0 * PI, 4.0 * PI][dim - 1]
}

/// int_0^{support h} W(r, h) S_d r^(d-1) dr by composite Gauss-Legendre; the panel edges fall on
/// every break point of the piecewise kernels (q = 1/3, 1/2, 2/3).
fn mass(kind: KernelKind, dim: usize, h: f64) -> f64 {
    let nodes = gauss_legendre(16);
    let panels = 600;
    let b = kind.support() * h;
    let width = b / panels as f64;
    let mut total = 0.0;
    for p in 0..panels {
        let a = p as f64 * width;
        for &(x, w) in &nodes {
            let r = a + 0.5 * width * (x + 1.0);
            total += 0.5 * width * w * kind.w(dim, r, h) * surface(dim) * r.powi(dim as i32 - 1);
        }
    }
    total
}

#[test]
fn every_kernel_is_normalised_in_every_dimension() {
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let err = (mass(kind, dim, 0.7) - 1.0).abs();
            println!("{:>13} {dim}D |int W dV - 1| = {err:.2e}", kind.name());
            assert!(err < 1e-10, "{} in {dim}D: normalisation error {err:e}", kind.name());
        }
    }
}

#[test]
fn cubic_spline_constants_are_the_exact_ones() {
    // sigma = 4/3, 40/(7 pi), 8/pi with support radius h; the notes' 2D 4/pi would fail here.
    let expected = [4.0 / 3.0, 40.0 / (7.0 * PI), 8.0 / PI];
    for dim in 1..=3 {
        let w0 = KernelKind::CubicSpline.w(dim, 0.0, 1.0);
        assert!((w0 - expected[dim - 1]).abs() < 1e-15, "{dim}D: W(0,1) = {w0}");
    }
    let wrong_2d = 4.0 / PI;
    assert!((KernelKind::CubicSpline.w(2, 0.0, 1.0) - wrong_2d).abs() > 0.1);
    // and the quadrature agrees that 4/pi would be off by a factor 10/7 * ... (not normalised)
    let scaled = mass(KernelKind::CubicSpline, 2, 1.0) * wrong_2d / expected[1];
    assert!((scaled - 1.0).abs() > 0.1);
}

#[test]
fn derivative_matches_finite_differences() {
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let h = 1.3;
            let mut worst: f64 = 0.0;
            for i in 1..400 {
                let r = i as f64 / 400.0 * kind.support() * h * 1.05;
                let eps = 1e-6;
                // skip points within eps of a break point of a piecewise kernel or the support edge
                let q = r / h;
                let near_break = [1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0, kind.support()]
                    .iter()
                    .any(|b| (q - b).abs() < 1e-4);
                if near_break {
                    continue;
                }
                let fd = (kind.w(dim, r + eps, h) - kind.w(dim, r - eps, h)) / (2.0 * eps);
                let scale = kind.w(dim, 0.0, h) / h;
                worst = worst.max((fd - kind.dw(dim, r, h)).abs() / scale);
            }
            println!("{:>13} {dim}D max |dW/dr - FD| / (W0/h) = {worst:.2e}", kind.name());
            assert!(worst < 1e-7, "{} {dim}D derivative error {worst:e}", kind.name());
        }
    }
}

#[test]
fn grad_scale_gives_dw_to_round_off_and_zero_outside_the_support() {
    fn check<K: Kernel, const D: usize>() {
        for h in [0.013, 0.37, 1.0, 2.9] {
            let s = GradScale::of::<K, D>(h);
            let peak =
                (0..=200).map(|i| K::dw::<D>(i as f64 / 200.0 * h, h).abs()).fold(0.0, f64::max);
            for i in 0..=240 {
                let r = i as f64 / 200.0 * K::SUPPORT * h;
                let (exact, scaled) = (K::dw::<D>(r, h), s.dw::<K, D>(r));
                if r * s.hinv >= K::SUPPORT {
                    assert_eq!(scaled, 0.0, "{} D={D} h={h} r={r}", K::NAME);
                } else {
                    let err = (scaled - exact).abs() / peak.max(1e-300);
                    assert!(err < 1e-14, "{} D={D} h={h} r={r}: {scaled} vs {exact}", K::NAME);
                }
            }
        }
    }
    for kind in KernelKind::ALL {
        with_kernel!(kind, K => {
            check::<K, 1>();
            check::<K, 2>();
            check::<K, 3>();
        })
    }
}

#[test]
fn dw_dh_matches_finite_differences() {
    for kind in KernelKind::ALL {
        with_kernel!(kind, K => {
            for i in 1..50 {
                let r = i as f64 / 50.0 * K::SUPPORT * 0.97;
                let (h, eps) = (1.0, 1e-6);
                let fd = (K::w::<3>(r, h + eps) - K::w::<3>(r, h - eps)) / (2.0 * eps);
                let q = r / h;
                if [1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0].iter().any(|b| (q - b).abs() < 1e-4) {
                    continue;
                }
                assert!((fd - K::dw_dh::<3>(r, h)).abs() < 1e-6, "{} r={r}", K::NAME);
            }
        })
    }
}

#[test]
fn zero_outside_support_and_non_negative_inside() {
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            let h = 0.5;
            let edge = kind.support() * h;
            for r in [edge, edge * 1.0001, edge * 2.0, 1e3] {
                assert_eq!(kind.w(dim, r, h), 0.0, "{} W({r})", kind.name());
                assert_eq!(kind.dw(dim, r, h), 0.0, "{} dW({r})", kind.name());
            }
            for i in 0..1000 {
                let r = i as f64 / 1000.0 * edge;
                assert!(kind.w(dim, r, h) >= 0.0, "{} W({r}) < 0", kind.name());
                if kind.has_gradient() {
                    assert!(kind.dw(dim, r, h) <= 0.0, "{} dW({r}) > 0", kind.name());
                }
            }
        }
    }
}

#[test]
fn kernel_scales_as_h_to_minus_d() {
    // W(r, h) = h^-d W(r/h, 1)
    for kind in KernelKind::ALL {
        for dim in 1..=3 {
            for (r, h) in [(0.1, 0.3), (0.25, 2.0), (0.7, 1.1)] {
                let lhs = kind.w(dim, r, h);
                let rhs = kind.w(dim, r / h, 1.0) / h.powi(dim as i32);
                assert!((lhs - rhs).abs() <= 1e-14 * rhs.abs().max(1.0), "{}", kind.name());
            }
        }
    }
}

#[test]
fn names_round_trip_and_unknown_names_are_refused() {
    for kind in KernelKind::ALL {
        assert_eq!(KernelKind::from_name(kind.name()), Ok(kind));
    }
    let err = KernelKind::from_name("cubic").unwrap_err();
    assert!(err.to_string().contains("wendland_c2"), "{err}");
}

#[test]
fn evaluate_refuses_bad_arguments() {
    let k = KernelKind::CubicSpline;
    assert!(evaluate(k, 4, &[0.0], &[1.0], false).unwrap_err().to_string().contains("dim"));
    assert!(evaluate(k, 3, &[0.0], &[0.0], false).unwrap_err().to_string().contains("h"));
    assert!(evaluate(k, 3, &[0.0], &[f64::NAN], false).is_err());
    assert!(evaluate(k, 3, &[f64::NAN], &[1.0], false).unwrap_err().to_string().contains("r"));
    assert_eq!(evaluate(k, 2, &[0.0], &[1.0], false).unwrap()[0], 40.0 / (7.0 * PI));
}
