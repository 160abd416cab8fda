//! The SPH interpolant at arbitrary points, scatter form:
//! `A(x) = sum_j w_j W(|x - x_j|, h_j)` over the particles whose own support reaches `x`
//! (w = m gives the density, w = m A / rho the interpolant of a field A).

use crate::error::{Result, SphError};
use crate::kernel::KernelKind;
use crate::space::Metric;
use crate::tree::{with_metric, KdTree, DEFAULT_LEAFSIZE};
use crate::with_kernel;
use rayon::prelude::*;

/// `c` sums per query point (`weights` is `n x c`, row-major), row-major `m x c`. Each point's
/// sum runs over the particles in tree order, so results do not depend on the threads.
pub fn interpolate_at<const D: usize>(
    kind: KernelKind,
    pos: &[[f64; D]],
    h: &[f64],
    weights: &[f64],
    c: usize,
    queries: &[[f64; D]],
    boxsize: Option<[f64; D]>,
) -> Result<Vec<f64>> {
    let n = pos.len();
    if c == 0 || weights.len() != n * c {
        return Err(SphError::invalid(
            "values",
            format!("needs {n} x {c} values, got {}", weights.len()),
        ));
    }
    super::check_h(n, h)?;
    if let Some(i) = weights.iter().position(|x| !x.is_finite()) {
        return Err(SphError::invalid(
            "values",
            format!("must be finite, got entry {i} = {}", weights[i]),
        ));
    }
    let tree = KdTree::new(pos, boxsize, DEFAULT_LEAFSIZE)?;
    let queries = tree.prepare_queries(queries)?;
    let perm = tree.permutation();
    let reach: Vec<f64> = perm.iter().map(|&p| kind.support() * h[p as usize]).collect();
    let node_reach = tree.node_max(&reach);
    let mut out = vec![0.0f64; queries.len() * c];
    with_kernel!(kind, K => with_metric!(tree, metric => {
        out.par_chunks_mut(c).zip(queries.par_iter()).for_each_init(Vec::new, |stack, (row, x)| {
            gather(&tree, metric, x, &reach, &node_reach, stack, |k, d2| {
                let j = perm[k] as usize;
                let w = K::w::<D>(d2.sqrt(), h[j]);
                for (o, v) in row.iter_mut().zip(&weights[j * c..(j + 1) * c]) {
                    *o += v * w;
                }
            });
        });
    }));
    Ok(out)
}

/// Call `f(k, d2)` for the tree positions `k` whose reach exceeds their distance from `x`.
#[inline(always)]
fn gather<M: Metric<D>, const D: usize>(
    tree: &KdTree<D>,
    metric: M,
    x: &[f64; D],
    reach: &[f64],
    node_reach: &[f64],
    stack: &mut Vec<usize>,
    mut f: impl FnMut(usize, f64),
) {
    let (nodes, points) = (tree.nodes(), tree.points());
    stack.clear();
    stack.push(0);
    while let Some(node) = stack.pop() {
        let nd = &nodes[node];
        let r = node_reach[node];
        if metric.box_dist2(x, &nd.lo, &nd.hi) >= r * r {
            continue;
        }
        if tree.is_leaf(node) {
            for k in nd.start as usize..nd.end as usize {
                let d2 = metric.dist2(x, &points[k]);
                if d2 < reach[k] * reach[k] {
                    f(k, d2);
                }
            }
        } else {
            stack.push(2 * node + 2);
            stack.push(2 * node + 1);
        }
    }
}
