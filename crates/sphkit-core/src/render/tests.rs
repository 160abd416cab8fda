use super::points::interpolate_at;
use super::*;
use crate::kernel::KernelKind;
use crate::parallel::with_workers;
use std::f64::consts::PI;

/// A small deterministic generator (xorshift), so the tests need no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const H_ONE: f64 = 0.0912871;

fn one_particle_grid() -> Grid {
    Grid::new([0.25, 0.75, 0.25, 0.75], 101, 101).unwrap()
}

#[test]
fn one_particle_column_and_mass() {
    let grid = one_particle_grid();
    let img =
        projection(KernelKind::CubicSpline, &[[0.5, 0.5, 0.5]], &[H_ONE], &[1.0], 2, &grid, None)
            .unwrap();
    let centre = img[50 * 101 + 50];
    let exact = 6.0 / (PI * H_ONE * H_ONE);
    let mass: f64 = img.iter().sum::<f64>() * grid.dx * grid.dy;
    println!("central column {centre:.4} (exact {exact:.4}), image mass - 1 = {:.2e}", mass - 1.0);
    assert!((centre / exact - 1.0).abs() < 2e-6);
    assert!((mass - 1.0).abs() < 1e-6);
}

#[test]
fn one_particle_slice() {
    let grid = one_particle_grid();
    let at = |z: f64| {
        slice(KernelKind::CubicSpline, &[[0.5, 0.5, 0.5]], &[H_ONE], &[1.0], (2, z), &grid, None)
            .unwrap()[50 * 101 + 50]
    };
    let (c0, c3) = (at(0.5), at(0.53));
    println!("slice centre {c0:.3} (3347.43), 0.03 away {c3:.3} (1891.15)");
    assert!((c0 - 8.0 / (PI * H_ONE.powi(3))).abs() < 1e-9 * c0);
    assert!((c3 - 1891.15).abs() < 0.01);
}

#[test]
fn mass_is_conserved_for_any_h() {
    // particles with h from 1/1000 to 1/20 of the box onto 256^2, kept inside the image
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 256, 256).unwrap();
    let mut rng = Rng(12345);
    let n = 2000;
    let h: Vec<f64> = (0..n).map(|_| (1e-3f64.ln() + rng.next() * 50f64.ln()).exp()).collect();
    let pos: Vec<[f64; 3]> = h
        .iter()
        .map(|&h| {
            let r = 3.0 * h;
            [r + (1.0 - 2.0 * r) * rng.next(), r + (1.0 - 2.0 * r) * rng.next(), rng.next()]
        })
        .collect();
    let m: Vec<f64> = (0..n).map(|_| 0.5 + rng.next()).collect();
    let total: f64 = m.iter().sum();
    for kind in KernelKind::ALL {
        for dim in [2usize, 3] {
            let img = if dim == 3 {
                projection(kind, &pos, &h, &m, 2, &grid, None).unwrap()
            } else {
                let p2: Vec<[f64; 2]> = pos.iter().map(|p| [p[0], p[1]]).collect();
                projection(kind, &p2, &h, &m, 2, &grid, None).unwrap()
            };
            let mass = img.iter().sum::<f64>() * grid.dx * grid.dy;
            println!(
                "{} {dim}D: image mass / particle mass - 1 = {:.2e}",
                kind.name(),
                mass / total - 1.0
            );
            assert!((mass / total - 1.0).abs() < 1e-6, "{} {dim}D", kind.name());
        }
    }
}

#[test]
fn single_particles_conserve_mass_at_every_size() {
    // one particle at a random sub-pixel offset, support from 0.01 to 40 pixels: to round-off
    // where pixels get area integrals or rescaled samples, to 1e-6 where samples are summed
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 128, 128).unwrap();
    let mut rng = Rng(7);
    for kind in KernelKind::ALL {
        let mut worst = 0.0f64;
        for k in 0..60 {
            let h = grid.dx * 0.01 * 4000f64.powf(k as f64 / 59.0) / kind.support();
            let p = [[0.5 + grid.dx * rng.next(), 0.5 + grid.dy * rng.next(), 0.5]];
            let img = projection(kind, &p, &[h], &[1.0], 2, &grid, None).unwrap();
            let mass = img.iter().sum::<f64>() * grid.dx * grid.dy;
            worst = worst.max((mass - 1.0).abs());
        }
        println!("{}: worst |mass - 1| {worst:.2e}", kind.name());
        assert!(worst < 1e-6, "{}", kind.name());
    }
}

#[test]
fn pixel_values_match_the_column_integral() {
    // large particles: every pixel against the column integrated numerically at its centre
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 64, 64).unwrap();
    let h = 0.3;
    let img =
        projection(KernelKind::WendlandC2, &[[0.52, 0.47, 0.1]], &[h], &[1.0], 2, &grid, None)
            .unwrap();
    let kind = KernelKind::WendlandC2;
    let mut worst = 0.0f64;
    for iy in 0..64 {
        for ix in 0..64 {
            let (x, y) = ((ix as f64 + 0.5) / 64.0 - 0.52, (iy as f64 + 0.5) / 64.0 - 0.47);
            let n = 4000;
            let col: f64 = (0..n)
                .map(|k| {
                    let z = -h + 2.0 * h * (k as f64 + 0.5) / n as f64;
                    kind.w(3, (x * x + y * y + z * z).sqrt(), h) * 2.0 * h / n as f64
                })
                .sum();
            worst = worst.max((img[iy * 64 + ix] - col).abs() * h * h);
        }
    }
    println!("worst pixel error / (1 / h^2): {worst:.2e}");
    assert!(worst < 1e-4);
}

#[test]
fn uniform_periodic_lattice_gives_rho_times_depth() {
    // 24^3 lattice in [0, 1)^3, rho = 1: the column is 1 everywhere, also on a region that wraps
    let n = 24;
    let mut pos = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                pos.push([
                    (i as f64 + 0.5) / n as f64,
                    (j as f64 + 0.5) / n as f64,
                    (k as f64 + 0.5) / n as f64,
                ]);
            }
        }
    }
    let m = vec![1.0 / pos.len() as f64; pos.len()];
    let h = vec![3.6 / n as f64; pos.len()];
    for kind in [KernelKind::CubicSpline, KernelKind::Quintic, KernelKind::WendlandC4] {
        for region in [[0.0, 1.0, 0.0, 1.0], [-0.3, 0.7, 0.45, 1.45]] {
            let grid = Grid::new(region, 100, 100).unwrap();
            let img = projection(kind, &pos, &h, &m, 2, &grid, Some([1.0, 1.0, 1.0])).unwrap();
            let worst = img.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
            println!("{} region {region:?}: worst |Sigma - 1| = {worst:.2e}", kind.name());
            // the SPH sum's own error on a lattice at h = 3.6 spacings (the renderer adds < 1e-6)
            assert!(worst < 1e-3, "{}", kind.name());
        }
    }
}

#[test]
fn images_do_not_depend_on_threads() {
    let mut rng = Rng(99);
    let pos: Vec<[f64; 3]> = (0..3000).map(|_| [rng.next(), rng.next(), rng.next()]).collect();
    let h: Vec<f64> = (0..3000).map(|_| 0.005 + 0.1 * rng.next()).collect();
    let m = vec![1.0; 3000];
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 200, 150).unwrap();
    let box3 = Some([1.0, 1.0, 1.0]);
    let run = |t| {
        with_workers(Some(t), || {
            let p = projection(KernelKind::CubicSpline, &pos, &h, &m, 1, &grid, box3).unwrap();
            let s = slice(KernelKind::Quintic, &pos, &h, &m, (0, 0.3), &grid, box3).unwrap();
            let q = interpolate_at(KernelKind::CubicSpline, &pos, &h, &m, 1, &pos[..500], box3)
                .unwrap();
            (p, s, q)
        })
        .unwrap()
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.2.iter().zip(&b.2).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn slice_and_points_agree_with_brute_force() {
    let mut rng = Rng(5);
    let n = 400;
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [rng.next(), rng.next(), rng.next()]).collect();
    let h: Vec<f64> = (0..n).map(|_| 0.05 + 0.2 * rng.next()).collect();
    let m: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    let b = [1.0, 1.0, 1.0];
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 20, 20).unwrap();
    let img = slice(KernelKind::CubicSpline, &pos, &h, &m, (1, 0.4), &grid, Some(b)).unwrap();
    let queries: Vec<[f64; 3]> = (0..400)
        .map(|k| [((k % 20) as f64 + 0.5) / 20.0, 0.4, ((k / 20) as f64 + 0.5) / 20.0])
        .collect();
    let at = interpolate_at(KernelKind::CubicSpline, &pos, &h, &m, 1, &queries, Some(b)).unwrap();
    for (k, x) in queries.iter().enumerate() {
        let brute: f64 = (0..n)
            .map(|j| {
                let d2: f64 = (0..3)
                    .map(|a| {
                        let d = x[a] - pos[j][a];
                        let d = d - (d).round();
                        d * d
                    })
                    .sum();
                m[j] * KernelKind::CubicSpline.w(3, d2.sqrt(), h[j])
            })
            .sum();
        assert!((img[k] - brute).abs() <= 1e-12 * brute.max(1.0), "slice pixel {k}");
        assert!((at[k] - brute).abs() <= 1e-12 * brute.max(1.0), "point {k}");
    }
}

#[test]
fn bad_input_names_the_argument() {
    let grid = one_particle_grid();
    let err = |r: Result<Vec<f64>>| match r {
        Err(crate::SphError::InvalidArgument { name, .. }) => name,
        other => panic!("expected an error, got {other:?}"),
    };
    let p = [[0.5, 0.5, 0.5]];
    assert_eq!(err(projection(KernelKind::CubicSpline, &p, &[-1.0], &[1.0], 2, &grid, None)), "h");
    assert_eq!(
        err(projection(KernelKind::CubicSpline, &p, &[0.1], &[f64::NAN], 2, &grid, None)),
        "weights"
    );
    assert_eq!(
        err(projection(KernelKind::CubicSpline, &p, &[0.1], &[1.0], 3, &grid, None)),
        "axis"
    );
    assert_eq!(
        err(projection(
            KernelKind::CubicSpline,
            &[[f64::NAN, 0.0, 0.0]],
            &[0.1],
            &[1.0],
            2,
            &grid,
            None
        )),
        "pos"
    );
    assert!(Grid::new([0.0, 0.0, 0.0, 1.0], 10, 10).is_err());
    assert!(Grid::new([0.0, 1.0, 0.0, 1.0], 0, 10).is_err());
}

#[test]
fn midpoint_sums_of_large_particles() {
    use super::column::Footprint;
    use super::sampled::midpoint_sum;
    use super::strips::Splat;
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 1000, 1000).unwrap();
    let mut rng = Rng(3);
    for kind in KernelKind::ALL {
        let fp = Footprint::get(kind, 3);
        let mut line = format!("{:>13}", kind.name());
        for reach_px in [4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 32.0, 48.0, 64.0, 100.0] {
            let mut worst = 0.0f64;
            for _ in 0..20 {
                let h = reach_px * grid.dx / fp.support;
                let s = Splat {
                    x: 0.5 + rng.next() * grid.dx,
                    y: 0.5 + rng.next() * grid.dy,
                    h,
                    reach: reach_px * grid.dx,
                    w: 1.0,
                    dz: 0.0,
                };
                worst = worst.max((midpoint_sum(&fp, &s, &grid) - 1.0).abs());
            }
            line += &format!(" {reach_px}:{worst:.1e}");
            let smooth = !matches!(kind, KernelKind::TopHat | KernelKind::Gaussian);
            if smooth && reach_px >= super::projection::RESCALE_BELOW {
                assert!(worst < 1e-6, "{} at {reach_px} pixels: {worst:.1e}", kind.name());
            }
        }
        println!("{line}");
    }
}

#[test]
#[ignore = "timing, run by hand: cargo test --release render_speed -- --ignored --nocapture"]
fn render_speed() {
    let mut rng = Rng(1);
    let n = 200_000;
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [rng.next(), rng.next(), rng.next()]).collect();
    let h = vec![0.02; n];
    let m = vec![1.0 / n as f64; n];
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], 1024, 1024).unwrap();
    for threads in [1, 2] {
        let t = std::time::Instant::now();
        let img = with_workers(Some(threads), || {
            projection(KernelKind::CubicSpline, &pos, &h, &m, 2, &grid, Some([1.0; 3])).unwrap()
        })
        .unwrap();
        let pixels = n as f64 * PI * (0.02f64 * 1024.0).powi(2);
        let dt = t.elapsed().as_secs_f64();
        println!(
            "{threads} threads: {dt:.3} s, {:.2} ns per pixel update, mean {:.6}",
            dt / pixels * 1e9,
            img.iter().sum::<f64>() / img.len() as f64
        );
    }
}

#[test]
fn pixel_averages_against_fine_sampling() {
    // the pixel mean of the column (256 x 256 sub-samples) against the exact and sampled branches
    use super::column::Footprint;
    let fp = Footprint::get(KernelKind::CubicSpline, 3);
    for reach_px in [1.0, 2.0, 4.0, 6.0, 12.0, 16.0, 24.0] {
        let n = 48;
        let grid = Grid::new([0.0, 1.0, 0.0, 1.0], n, n).unwrap();
        let h = reach_px / n as f64;
        let (px, py) = (0.5 + 0.37 / n as f64, 0.5 + 0.81 / n as f64);
        let img =
            projection(KernelKind::CubicSpline, &[[px, py, 0.5]], &[h], &[1.0], 2, &grid, None)
                .unwrap();
        let sub = 128;
        let mut worst = 0.0f64;
        let peak = fp.at_s2(0.0) / (h * h);
        for iy in 0..n {
            for ix in 0..n {
                let mut acc = 0.0;
                for a in 0..sub {
                    for b in 0..sub {
                        let x = (ix as f64 + (a as f64 + 0.5) / sub as f64) / n as f64 - px;
                        let y = (iy as f64 + (b as f64 + 0.5) / sub as f64) / n as f64 - py;
                        acc += fp.at_s2((x * x + y * y) / (h * h));
                    }
                }
                let mean = acc / (sub * sub) as f64 / (h * h);
                worst = worst.max((img[iy * n + ix] - mean).abs() / peak);
            }
        }
        println!("reach {reach_px} px: worst |pixel - pixel mean| / peak = {worst:.1e}");
        // area integrals below 4 pixels, Gauss 2 x 2 below 16, centre samples beyond
        let bound = match reach_px {
            r if r < 4.0 => 3e-5,
            r if r < 16.0 => 1e-3,
            r => 4e-3 * (16.0 / r) * (16.0 / r),
        };
        assert!(worst < bound, "reach {reach_px}: {worst:.1e}");
    }
}
