//! k-nearest-neighbour queries of one point: depth-first, nearer child first (Friedman, Bentley & Finkel
//! 1977), with a candidate buffer instead of a sorted list: points within the current bound are
//! appended, and when the buffer holds `3k` of them a selection keeps the `k` nearest and
//! tightens the bound. The search starts from the bound `d_k(prev) + |x - prev|` given by the
//! previous query of the same thread (triangle inequality); queries in tree order are close, so
//! this prunes from the first leaf on.
//!
//! Many queries at once (the tree's own points, or arbitrary ones) go through the batched search
//! of `knn_group.rs`, which uses this one only where its estimates fail.
//!
//! Ties are ordered by the caller's index: the result equals a brute-force sort of all points by
//! (distance, index), whatever the tree's shape or the thread count.

use super::{KdTree, Queries};
use crate::error::{Result, SphError};
use crate::parallel::SharedMut;
use crate::space::Metric;
use std::cmp::Ordering;

/// Per-thread state of kNN searches.
pub struct KnnSearch<const D: usize> {
    pub(super) k: usize,
    /// Candidates `(squared distance, tree position)`; after a search, the k nearest, sorted.
    pub(super) buf: Vec<(f64, u32)>,
    stack: Vec<(usize, f64)>,
    /// The previous query and its k-th distance, and (in `buf`) its neighbours: bounds.
    pub(super) prev: Option<([f64; D], f64)>,
    /// Whether results are sorted (otherwise only the k-th nearest is placed last).
    pub(super) sorted: bool,
}

impl<const D: usize> KnnSearch<D> {
    /// A searcher for `k` neighbours.
    pub fn new(k: usize) -> Self {
        KnnSearch {
            k,
            buf: Vec::with_capacity(4 * k),
            stack: Vec::with_capacity(64),
            prev: None,
            sorted: true,
        }
    }

    /// The result of the last search: `(squared distance, tree position)`, nearest first.
    pub fn result(&self) -> &[(f64, u32)] {
        &self.buf
    }
}

impl<const D: usize> KdTree<D> {
    /// The `k` nearest neighbours of each query, sorted by distance (ties by index), written
    /// row by row into `dist` and `index` (each `n_queries * k` long, caller's order).
    pub fn knn(
        &self,
        queries: Queries<'_, D>,
        k: usize,
        dist: &mut [f64],
        index: &mut [i64],
    ) -> Result<()> {
        self.check_k(k)?;
        let m = match queries {
            Queries::Own => self.len(),
            Queries::Points(q) => q.len(),
        };
        if dist.len() != m * k || index.len() != m * k {
            return Err(SphError::invalid("out", "output arrays must have n_queries * k entries"));
        }
        let write_row = |row: &[(f64, u32)], drow: &mut [f64], irow: &mut [i64]| {
            for (c, &(d2, j)) in row.iter().enumerate() {
                drow[c] = d2.sqrt();
                irow[c] = self.perm[j as usize] as i64;
            }
        };
        let (dptr, iptr) = (SharedMut(dist.as_mut_ptr()), SharedMut(index.as_mut_ptr()));
        // SAFETY: each row r < m is written by exactly one query (r is a tree position mapped
        // through the permutation, or a query number), inside the m * k slices checked above.
        let row = |r: usize| unsafe {
            (
                std::slice::from_raw_parts_mut(dptr.get().add(r * k), k),
                std::slice::from_raw_parts_mut(iptr.get().add(r * k), k),
            )
        };
        match queries {
            Queries::Own => self.knn_each_own(k, |i, nb| {
                let (drow, irow) = row(self.perm[i] as usize);
                write_row(nb, drow, irow);
            }),
            Queries::Points(q) => {
                let q = self.prepare_queries(q)?;
                self.knn_each_query(&q, k, |i, nb| {
                    let (drow, irow) = row(i);
                    write_row(nb, drow, irow);
                });
            }
        }
        Ok(())
    }

    /// Refuse `k` outside `1..=n`.
    pub fn check_k(&self, k: usize) -> Result<()> {
        if k < 1 || k > self.len() {
            return Err(SphError::invalid(
                "k",
                format!("must be between 1 and the number of points ({}), got {k}", self.len()),
            ));
        }
        Ok(())
    }

    /// Order candidates by (squared distance, caller index).
    #[inline(always)]
    pub(super) fn closer(&self, a: &(f64, u32), b: &(f64, u32)) -> Ordering {
        a.0.total_cmp(&b.0).then_with(|| self.perm[a.1 as usize].cmp(&self.perm[b.1 as usize]))
    }

    /// Keep the k nearest candidates of the buffer, and any others tied with the k-th; returns
    /// the new bound (the k-th squared distance). Non-negative f64 order as their bit patterns.
    #[inline]
    fn shrink(&self, buf: &mut Vec<(f64, u32)>, k: usize) -> f64 {
        if buf.len() > k {
            buf.select_nth_unstable_by_key(k - 1, |c| c.0.to_bits());
            let v = buf[k - 1].0;
            let mut len = k;
            for i in k..buf.len() {
                if buf[i].0 == v {
                    buf.swap(len, i);
                    len += 1;
                }
            }
            buf.truncate(len);
            v
        } else {
            buf.iter().fold(0.0f64, |m, c| m.max(c.0))
        }
    }

    /// Reduce the buffer to the k nearest, sorted by (distance, caller index).
    #[inline]
    pub(super) fn finish(&self, buf: &mut Vec<(f64, u32)>, k: usize, sorted: bool) {
        if !sorted {
            // the k nearest in any order, the k-th last (ties at the k-th: any of them)
            if buf.len() > k {
                buf.select_nth_unstable_by_key(k - 1, |c| c.0.to_bits());
                buf.truncate(k);
            } else if let Some(m) = (0..buf.len()).max_by_key(|&i| buf[i].0.to_bits()) {
                buf.swap(m, k - 1);
            }
            return;
        }
        if buf.len() > 2 * k {
            self.shrink(buf, k);
        }
        buf.sort_unstable_by_key(|c| c.0.to_bits());
        if buf.windows(2).any(|w| w[0].0 == w[1].0) {
            buf.sort_unstable_by(|a, b| self.closer(a, b));
        }
        buf.truncate(k);
    }

    /// The k nearest points to `x`, left sorted in `s.buf`.
    pub fn search<M: Metric<D>>(&self, metric: M, x: &[f64; D], s: &mut KnnSearch<D>) {
        let bound = s.prev.map_or(f64::INFINITY, |(p, dk)| {
            (dk + metric.dist2(x, &p).sqrt()) * (1.0 + 1e-9) + 1e-300
        });
        // the previous query's k neighbours (still in the buffer) are k real points: the
        // farthest of them from x bounds d_k(x) exactly
        let from_prev = match s.prev {
            Some(_) => s
                .buf
                .iter()
                .map(|&(_, j)| metric.dist2(x, &self.points[j as usize]))
                .fold(0.0, f64::max),
            None => f64::INFINITY,
        };
        self.search_within(metric, x, s, (bound * bound).min(from_prev));
        if s.buf.len() < s.k {
            // the bound was too tight (only possible through rounding): search without it
            self.search_within(metric, x, s, f64::INFINITY);
        }
        self.finish(&mut s.buf, s.k, s.sorted);
        s.prev = Some((*x, s.buf[s.k - 1].0.sqrt()));
    }

    /// Depth-first search for the k nearest points with squared distance <= `bound2`.
    #[inline]
    fn search_within<M: Metric<D>>(
        &self,
        metric: M,
        x: &[f64; D],
        s: &mut KnnSearch<D>,
        mut bound2: f64,
    ) {
        let k = s.k;
        let limit = 3 * k.max(8);
        s.buf.clear();
        s.stack.clear();
        s.stack.push((0, 0.0));
        while let Some((node, bd2)) = s.stack.pop() {
            if bd2 > bound2 {
                continue;
            }
            if self.is_leaf(node) {
                let nd = &self.nodes[node];
                for j in nd.start as usize..nd.end as usize {
                    let d2 = metric.dist2(x, &self.points[j]);
                    if d2 <= bound2 {
                        s.buf.push((d2, j as u32));
                    }
                }
                if s.buf.len() >= limit || (bound2 == f64::INFINITY && s.buf.len() >= k) {
                    bound2 = self.shrink(&mut s.buf, k);
                }
            } else {
                let (l, r) = (2 * node + 1, 2 * node + 2);
                let dl = metric.box_dist2(x, &self.nodes[l].lo, &self.nodes[l].hi);
                let dr = metric.box_dist2(x, &self.nodes[r].lo, &self.nodes[r].hi);
                if dl <= dr {
                    s.stack.push((r, dr));
                    s.stack.push((l, dl));
                } else {
                    s.stack.push((l, dl));
                    s.stack.push((r, dr));
                }
            }
        }
        self.shrink(&mut s.buf, k);
    }
}
