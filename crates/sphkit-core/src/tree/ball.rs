//! Radius (ball) queries: all points with `|x - y| <= r`, in compressed-row form.

use super::{KdTree, Queries};
use crate::error::{Result, SphError};
use crate::parallel::SharedMut;
use crate::space::Metric;
use rayon::prelude::*;

/// Queries (own points: about, in whole leaves) per parallel work item.
const CHUNK: usize = 512;

/// Neighbours of each query in compressed-row (CSR) form: the neighbours of query `q` are
/// `indices[offsets[q]..offsets[q + 1]]`, sorted by index.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbours {
    /// `n_queries + 1` row offsets.
    pub offsets: Vec<i64>,
    /// Caller's indices of the neighbours.
    pub indices: Vec<i64>,
    /// Distances, parallel to `indices`, when asked for.
    pub distances: Option<Vec<f64>>,
}

/// One chunk of rows: counts per row, then the rows' (index, distance) pairs.
type Rows = (Vec<usize>, Vec<(u32, f64)>);

impl<const D: usize> KdTree<D> {
    /// Call `f(j, d2)` for every point `j` (tree position) with squared distance `d2 <= r2` from `x`.
    #[inline]
    pub fn for_each_within<M: Metric<D>>(
        &self,
        metric: M,
        x: &[f64; D],
        r2: f64,
        stack: &mut Vec<usize>,
        mut f: impl FnMut(usize, f64),
    ) {
        stack.clear();
        stack.push(0);
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node];
            if metric.box_dist2(x, &nd.lo, &nd.hi) > r2 {
                continue;
            }
            if self.is_leaf(node) {
                for j in nd.start as usize..nd.end as usize {
                    let d2 = metric.dist2(x, &self.points[j]);
                    if d2 <= r2 {
                        f(j, d2);
                    }
                }
            } else {
                stack.push(2 * node + 2);
                stack.push(2 * node + 1);
            }
        }
    }

    /// All points within `radius` of each query: `radius` holds one value or one per query.
    pub fn query_radius(
        &self,
        queries: Queries<'_, D>,
        radius: &[f64],
        return_distance: bool,
    ) -> Result<Neighbours> {
        let owned;
        let (pts, m): (&[[f64; D]], usize) = match queries {
            Queries::Own => (&self.points, self.len()),
            Queries::Points(q) => {
                owned = self.prepare_queries(q)?;
                (&owned, owned.len())
            }
        };
        if radius.len() != 1 && radius.len() != m {
            return Err(SphError::invalid(
                "r",
                format!("must be a scalar or one radius per query ({m}), got {}", radius.len()),
            ));
        }
        if let Some(i) = radius.iter().position(|r| !(r.is_finite() && *r >= 0.0)) {
            return Err(SphError::invalid(
                "r",
                format!("must be finite and >= 0, got r[{i}] = {}", radius[i]),
            ));
        }
        // For own points, rows are computed in tree order; the radius is the caller's.
        let own = matches!(queries, Queries::Own);
        let radius_of = |pos: usize| {
            if radius.len() == 1 {
                radius[0]
            } else if own {
                radius[self.perm[pos] as usize]
            } else {
                radius[pos]
            }
        };
        let push_row = |(counts, rows): &mut Rows,
                        found: &mut dyn Iterator<Item = (usize, f64)>| {
            let before = rows.len();
            rows.extend(found.map(|(j, d2)| (self.perm[j], d2.sqrt())));
            rows[before..].sort_unstable_by_key(|&(id, _)| id);
            counts.push(rows.len() - before);
        };
        if own {
            // a leaf at a time, with one walk per leaf (see `knn_group.rs`)
            let chunks = self.within_each_own_leaf(
                radius_of,
                CHUNK / super::DEFAULT_LEAFSIZE,
                || (Vec::with_capacity(CHUNK), Vec::new()),
                |out: &mut Rows, _, found| {
                    push_row(out, &mut found.iter().map(|&(d2, j)| (j as usize, d2)))
                },
            );
            return Ok(assemble(&chunks, &self.perm, return_distance));
        }
        let (chunks, order) = self.within_each_query(
            pts,
            radius_of,
            || (Vec::new(), Vec::new()),
            |out: &mut Rows, _, found| {
                push_row(out, &mut found.iter().map(|&(d2, j)| (j as usize, d2)))
            },
        );
        Ok(assemble(&chunks, &order, return_distance))
    }
}

/// Concatenate chunk rows into CSR; `perm` maps each computed row (tree position, or sorted
/// query) to its output row (caller's point or query number). Row lengths first, then every
/// chunk copies its rows to their places in parallel.
fn assemble(chunks: &[Rows], perm: &[u32], return_distance: bool) -> Neighbours {
    let m: usize = chunks.iter().map(|(c, _)| c.len()).sum();
    let out_row = |pos: usize| perm[pos] as usize;
    // first computed row of each chunk
    let mut first = Vec::with_capacity(chunks.len());
    let mut pos = 0;
    for (counts, _) in chunks {
        first.push(pos);
        pos += counts.len();
    }
    let mut offsets = vec![0i64; m + 1];
    for ((counts, _), &f) in chunks.iter().zip(&first) {
        for (t, &c) in counts.iter().enumerate() {
            offsets[out_row(f + t) + 1] = c as i64;
        }
    }
    for r in 0..m {
        offsets[r + 1] += offsets[r];
    }
    let total = offsets[m] as usize;
    let mut indices = vec![0i64; total];
    let mut distances = return_distance.then(|| vec![0.0f64; total]);
    let ip = SharedMut(indices.as_mut_ptr());
    let dp = distances.as_mut().map(|d| SharedMut(d.as_mut_ptr()));
    chunks.par_iter().zip(&first).for_each(|((counts, rows), &f)| {
        let mut at = 0;
        for (t, &c) in counts.iter().enumerate() {
            let start = offsets[out_row(f + t)] as usize;
            for (e, &(id, d)) in rows[at..at + c].iter().enumerate() {
                // SAFETY: output row out_row(f + t) owns indices[start..start + c], and every
                // output row comes from exactly one computed row (perm is a permutation).
                unsafe {
                    *ip.get().add(start + e) = id as i64;
                    if let Some(dp) = &dp {
                        *dp.get().add(start + e) = d;
                    }
                }
            }
            at += c;
        }
    });
    Neighbours { offsets, indices, distances }
}
