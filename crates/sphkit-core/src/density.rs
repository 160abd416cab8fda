//! SPH density, interpolation and gradients (lecture notes; Monaghan 1992, ARA&A 30, 543;
//! Price 2012, JCP 231, 759, Sec. 2), as gather sums over the neighbours inside particle i's
//! own support: `W_ij = W(|x_i - x_j|, h_i)`, `grad_i W_ij = dW/dr (x_i - x_j) / r`.
//!
//! Every function here works in tree order; see [`crate::sph`] for the caller-order front end.

use crate::kernel::Kernel;
use crate::parallel::by_lanes;
use crate::particles::Pair;
use crate::space::Metric;
use crate::tree::{with_metric, KdTree, DEFAULT_LEAFSIZE};

/// How a gradient is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GradientForm {
    /// `sum_j m_j / rho_j A_j grad W_ij` (lecture notes).
    Standard,
    /// `sum_j m_j / rho_j (A_j - A_i) grad W_ij`: exact for constant fields (Monaghan 1992, eq. 2.9).
    Difference,
    /// The difference form times the inverse of `-sum_j m_j / rho_j x_ij grad W_ij^T`: exact for
    /// linear fields (Price 2012, Sec. 2.4; Bonet & Lok 1999).
    Corrected,
}

/// Leaves per parallel task of [`gather`] (about 500 particles).
const LEAVES_PER_TASK: usize = 512 / DEFAULT_LEAFSIZE;

/// Run `f(i, pair)` over every neighbour of every particle i inside `support * h_i`, in
/// parallel, collecting `c` outputs per particle (tree order). The neighbours are found a leaf
/// at a time (one tree walk per leaf, vectorised distances, as the kNN path does), each
/// particle's in the order of that scan, which depends on the tree only (not on the threads).
fn gather<const D: usize>(
    tree: &KdTree<D>,
    support_h: impl Fn(usize) -> f64 + Sync,
    c: usize,
    f: impl Fn(usize, &Pair<D>, &mut [f64]) + Sync,
    finish: impl Fn(usize, &mut [f64]) + Sync,
) -> Vec<f64> {
    let pts = tree.points();
    let chunks = with_metric!(tree, metric => tree.within_each_own_leaf(
        &support_h,
        LEAVES_PER_TASK,
        Vec::new,
        #[inline(always)]
        |out: &mut Vec<f64>, i, near: &[(f64, u32)]| {
            let start = out.len();
            out.resize(start + c, 0.0);
            let row = &mut out[start..];
            let hi = support_h(i);
            for &(d2, j) in near {
                let (j, r) = (j as usize, d2.sqrt());
                if r < hi {
                    f(i, &Pair { j, dx: metric.separation(&pts[i], &pts[j]), r }, row);
                }
            }
            finish(i, row);
        },
    ));
    chunks.concat()
}

/// `rho_i = sum_j m_j W(r_ij, h_i)`, i included (lecture notes; Monaghan 1992, eq. 2.7).
pub fn density_sum<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    mass: &[f64],
    h: &[f64],
) -> Vec<f64> {
    let chunks = tree.within_each_own_leaf(
        |i| K::SUPPORT * h[i],
        LEAVES_PER_TASK,
        Vec::new,
        #[inline(always)]
        |out: &mut Vec<f64>, i, near: &[(f64, u32)]| {
            out.push(density_row::<K, D>(near, mass, h[i]))
        },
    );
    chunks.concat()
}

// rho_i = sigma h_i^-d sum_j m_j f(r_ij / h_i)
/// One particle's density from its candidates `(r^2, j)`: four partial sums, one per lane, so
/// that the loop vectorises (the order of the terms depends only on the candidates' order).
#[inline(always)]
fn density_row<K: Kernel, const D: usize>(near: &[(f64, u32)], mass: &[f64], h: f64) -> f64 {
    const L: usize = 4;
    let support = K::SUPPORT * h;
    let mut acc = [0.0f64; L];
    by_lanes::<_, L>(near, |t, (d2, j)| {
        let r = d2.sqrt();
        let m = if r < support { mass[j as usize] } else { 0.0 };
        acc[t] += m * K::f(r / h, D);
    });
    let total = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    K::sigma(D) * (1.0 / h).powi(D as i32) * total
}

/// `A_i = sum_j m_j / rho_j A_j W(r_ij, h_i)` for a field of `c` components (lecture notes).
pub fn interpolate_sum<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    mass: &[f64],
    rho: &[f64],
    h: &[f64],
    field: &[f64],
    c: usize,
) -> Vec<f64> {
    gather(
        tree,
        |i| K::SUPPORT * h[i],
        c,
        #[inline(always)]
        |i, p, out| {
            let wv = mass[p.j] / rho[p.j] * K::w::<D>(p.r, h[i]);
            for a in 0..c {
                out[a] += wv * field[p.j * c + a];
            }
        },
        |_, _| {},
    )
}

/// `grad_i W_ij = dW/dr(r_ij, h_i) (x_i - x_j) / r_ij` (zero at r = 0).
#[inline(always)]
pub fn grad_w<K: Kernel, const D: usize>(p: &Pair<D>, h: f64) -> [f64; D] {
    if p.r == 0.0 {
        return [0.0; D];
    }
    let s = K::dw::<D>(p.r, h) / p.r;
    p.dx.map(|x| s * x)
}

/// Gradient of a field of `c` components: `out[i][a][b] = d A_a / d x_b` at particle i.
pub fn gradient_sum<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    mass: &[f64],
    rho: &[f64],
    h: &[f64],
    field: &[f64],
    c: usize,
    form: GradientForm,
) -> Vec<f64> {
    // per particle: c * D gradient sums, then (corrected form) the D x D matrix
    // M_ab = sum_j V_j x_ij,a (grad_i W_ij)_b
    let extra = if form == GradientForm::Corrected { D * D } else { 0 };
    let width = c * D + extra;
    let sums = gather(
        tree,
        |i| K::SUPPORT * h[i],
        width,
        #[inline(always)]
        |i, p, out| {
            let g = grad_w::<K, D>(p, h[i]);
            let v = mass[p.j] / rho[p.j];
            for a in 0..c {
                let value = match form {
                    GradientForm::Standard => field[p.j * c + a],
                    _ => field[p.j * c + a] - field[i * c + a],
                };
                for b in 0..D {
                    out[a * D + b] += v * value * g[b];
                }
            }
            if extra > 0 {
                for a in 0..D {
                    for b in 0..D {
                        out[c * D + a * D + b] += v * p.dx[a] * g[b];
                    }
                }
            }
        },
        |_, row| {
            if extra > 0 {
                correct::<D>(row, c);
            }
        },
    );
    if extra == 0 {
        return sums;
    }
    sums.chunks(width).flat_map(|row| row[..c * D].to_vec()).collect()
}

/// Linear-exact correction: for A linear, `S_a = sum_j V_j (A_j - A_i) grad W = -M^T g_a`, so
/// `g_a = -M^-T S_a` (solved by Gaussian elimination with partial pivoting; left as is when M is
/// singular).
fn correct<const D: usize>(row: &mut [f64], c: usize) {
    let mut mt = [[0.0; D]; D];
    for a in 0..D {
        for b in 0..D {
            mt[a][b] = -row[c * D + b * D + a];
        }
    }
    for comp in 0..c {
        let mut rhs = [0.0; D];
        rhs.copy_from_slice(&row[comp * D..(comp + 1) * D]);
        if let Some(g) = solve::<D>(mt, rhs) {
            row[comp * D..(comp + 1) * D].copy_from_slice(&g);
        }
    }
}

/// Solve `A x = b` for a small dense matrix; None when singular.
pub fn solve<const D: usize>(mut a: [[f64; D]; D], mut b: [f64; D]) -> Option<[f64; D]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..D {
        let piv = (col..D).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale || scale == 0.0 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..D {
            let f = a[row][col] / a[col][col];
            for k in col..D {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; D];
    for row in (0..D).rev() {
        let s: f64 = (row + 1..D).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}
