//! k-nearest-neighbour queries: depth-first, nearer child first (Friedman, Bentley & Finkel
//! 1977), with a candidate buffer instead of a sorted list: points within the current bound are
//! appended, and when the buffer holds `3k` of them a selection keeps the `k` nearest and
//! tightens the bound. The search starts from the bound `d_k(prev) + |x - prev|` given by the
//! previous query of the same thread (triangle inequality); queries in tree order are close, so
//! this prunes from the first leaf on.
//!
//! Ties are ordered by the caller's index: the result equals a brute-force sort of all points by
//! (distance, index), whatever the tree's shape or the thread count.

use super::{with_metric, KdTree, Queries};
use crate::error::{Result, SphError};
use crate::parallel::SharedMut;
use crate::space::Metric;
use rayon::prelude::*;
use std::cmp::Ordering;

/// The guessed k-th distance of a point of a leaf: this times that of the nearest point done.
const GUESS: f64 = 1.1;
/// A leaf's neighbour search reaches this times its estimated k-th neighbour distance.
const REACH: f64 = 1.25;

/// Per-thread state of kNN searches.
pub struct KnnSearch<const D: usize> {
    k: usize,
    /// Candidates `(squared distance, tree position)`; after a search, the k nearest, sorted.
    buf: Vec<(f64, u32)>,
    stack: Vec<(usize, f64)>,
    prev: Option<([f64; D], f64)>,
    /// Whether results are sorted (otherwise only the k-th nearest is placed last).
    sorted: bool,
    /// Candidate slots of the grouped search.
    cand: Vec<(f64, u32)>,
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
            cand: Vec::new(),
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
        match queries {
            Queries::Own => {
                let (dptr, iptr) = (SharedMut(dist.as_mut_ptr()), SharedMut(index.as_mut_ptr()));
                self.knn_each_own(k, |i, row| {
                    let r = self.perm[i] as usize;
                    // SAFETY: perm is a permutation, so each row r is written by exactly one
                    // query, and rows lie inside the m * k slices checked above.
                    let (drow, irow) = unsafe {
                        (
                            std::slice::from_raw_parts_mut(dptr.get().add(r * k), k),
                            std::slice::from_raw_parts_mut(iptr.get().add(r * k), k),
                        )
                    };
                    write_row(row, drow, irow);
                });
            }
            Queries::Points(q) => {
                let q = self.prepare_queries(q)?;
                with_metric!(self, metric => {
                    dist.par_chunks_mut(k).zip(index.par_chunks_mut(k)).zip(q.par_iter()).for_each_init(
                        || KnnSearch::new(k),
                        |s, ((drow, irow), x)| {
                            self.search(metric, x, s);
                            write_row(&s.buf, drow, irow);
                        },
                    )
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

    /// For every own point `i` (tree position), in parallel and in tree order, call
    /// `f(i, neighbours)` with its `k` nearest `(squared distance, tree position)`, nearest first.
    /// `k` must be in `1..=n` (see [`KdTree::check_k`]).
    ///
    /// Points are searched a leaf at a time: one exact search for the leaf's first point `p0`
    /// bounds every other point's k-th distance, `d_k(p) <= d_k(p0) + |p - p0|` (triangle
    /// inequality); one walk collects the leaves within the largest of these bounds of the
    /// leaf's box, and each point then scans only those leaves.
    pub fn knn_each_own(&self, k: usize, f: impl Fn(usize, &[(f64, u32)]) + Sync) {
        self.knn_each_own_with(k, true, f)
    }

    /// As [`KdTree::knn_each_own`], but each row in no particular order except that its last
    /// entry is the k-th nearest (cheaper, for sums over the neighbours).
    pub fn knn_each_own_unsorted(&self, k: usize, f: impl Fn(usize, &[(f64, u32)]) + Sync) {
        self.knn_each_own_with(k, false, f)
    }

    fn knn_each_own_with(&self, k: usize, sorted: bool, f: impl Fn(usize, &[(f64, u32)]) + Sync) {
        with_metric!(self, metric => {
            (self.first_leaf..self.nodes.len()).into_par_iter().with_min_len(8).for_each_init(
                || (KnnSearch { sorted, ..KnnSearch::new(k) }, Vec::new(), Vec::new()),
                |(s, leaves, stack), leaf| self.knn_leaf(metric, leaf, s, leaves, stack, &f),
            )
        });
    }

    /// The kNN of every point of one leaf (see [`KdTree::knn_each_own`]).
    fn knn_leaf<M: Metric<D>>(
        &self,
        metric: M,
        leaf: usize,
        s: &mut KnnSearch<D>,
        leaves: &mut Vec<usize>,
        stack: &mut Vec<usize>,
        f: &impl Fn(usize, &[(f64, u32)]),
    ) {
        let nd = self.nodes[leaf];
        let (start, end) = (nd.start as usize, nd.end as usize);
        if start == end {
            return;
        }
        let k = s.k;
        s.prev = None;
        let mut reach = match self.reach_estimate(leaf, k) {
            Some(r) => r,
            None => {
                // no volume to estimate a density from (duplicates, points on a plane): one
                // exact search sets the scale
                self.search(metric, &self.points[start], s);
                s.buf[k - 1].0.sqrt() * REACH
            }
        };
        let mut cand = std::mem::take(&mut s.cand);
        self.collect_leaves(metric, leaf, reach, leaves, stack, &mut cand);
        // (point, k-th distance) of the leaf's points done so far
        let mut done: [([f64; D], f64); 64] = [([0.0; D], 0.0); 64];
        let mut n_done = 0;
        for i in start..end {
            let x = &self.points[i];
            // guess: the nearest done point's k-th distance, a little enlarged; if at least k
            // points lie inside a radius, they include the k nearest (and all their ties)
            let mut guess = reach;
            let mut near2 = f64::INFINITY;
            for (q, dk) in &done[..n_done] {
                let d2 = metric.dist2(x, q);
                if d2 < near2 {
                    (near2, guess) = (d2, (dk * GUESS).min(reach));
                }
            }
            let mut len = 0;
            if guess < reach {
                len = Self::scan(
                    metric,
                    x,
                    leaves,
                    &self.nodes,
                    &self.points,
                    guess * guess,
                    &mut cand,
                );
            }
            if len < k {
                len = Self::scan(
                    metric,
                    x,
                    leaves,
                    &self.nodes,
                    &self.points,
                    reach * reach,
                    &mut cand,
                );
            }
            if len >= k {
                s.buf.clear();
                s.buf.extend_from_slice(&cand[..len]);
                self.finish(&mut s.buf, k, s.sorted);
            } else {
                // fewer than k points within the reach: search the tree for this one, and
                // widen the reach for the rest of the leaf
                self.search(metric, x, s);
                reach = reach.max(s.buf[k - 1].0.sqrt() * REACH);
                self.collect_leaves(metric, leaf, reach, leaves, stack, &mut cand);
            }
            let dk = s.buf[k - 1].0.sqrt();
            s.prev = Some((*x, dk));
            if n_done < done.len() {
                done[n_done] = (*x, dk);
                n_done += 1;
            }
            f(i, &s.buf);
        }
        s.cand = cand;
    }

    /// An estimate of the k-th neighbour distance in leaf `leaf`, enlarged by [`REACH`]: from
    /// the mean density of its smallest ancestor holding `4k` points (or the root),
    /// `n / V_box = k / (V_D d_k^D)`. `None` when that box has no volume.
    fn reach_estimate(&self, leaf: usize, k: usize) -> Option<f64> {
        let mut node = leaf;
        let count = |nd: &super::Node<D>| (nd.end - nd.start) as f64;
        while node > 0 && count(&self.nodes[node]) < (4 * k) as f64 {
            node = (node - 1) / 2;
        }
        let nd = &self.nodes[node];
        let volume: f64 = (0..D).map(|a| nd.hi[a] - nd.lo[a]).product();
        let unit_ball = [2.0, std::f64::consts::PI, 4.0 / 3.0 * std::f64::consts::PI][D - 1];
        let dk = (k as f64 * volume / (count(nd) * unit_ball)).powf(1.0 / D as f64);
        (dk > 0.0 && dk.is_finite()).then_some(dk * REACH)
    }

    /// The leaves within `reach` of leaf `leaf`'s box, and candidate slots for all their points.
    fn collect_leaves<M: Metric<D>>(
        &self,
        metric: M,
        leaf: usize,
        reach: f64,
        leaves: &mut Vec<usize>,
        stack: &mut Vec<usize>,
        cand: &mut Vec<(f64, u32)>,
    ) {
        let nd = &self.nodes[leaf];
        // a hair wider than the reach, so that rounding cannot drop a leaf at the edge
        let r2 = (reach * (1.0 + 1e-9)) * (reach * (1.0 + 1e-9));
        leaves.clear();
        stack.clear();
        stack.push(0);
        while let Some(node) = stack.pop() {
            let b = &self.nodes[node];
            if metric.box_box_dist2((&nd.lo, &nd.hi), (&b.lo, &b.hi)) > r2 {
                continue;
            }
            if self.is_leaf(node) {
                leaves.push(node);
            } else {
                stack.push(2 * node + 2);
                stack.push(2 * node + 1);
            }
        }
        let total: usize =
            leaves.iter().map(|&l| (self.nodes[l].end - self.nodes[l].start) as usize).sum();
        // sized once per leaf: refilling them per point would cost as much as the search
        if cand.len() < total + 1 {
            cand.resize(total + 1, (0.0, 0));
        }
    }

    /// Append every point of `leaves` within `r2` of `x` to `cand` (branch-free: each point is
    /// written, the length advances only for those inside); returns how many.
    #[inline(always)]
    fn scan<M: Metric<D>>(
        metric: M,
        x: &[f64; D],
        leaves: &[usize],
        nodes: &[super::Node<D>],
        points: &[[f64; D]],
        r2: f64,
        cand: &mut [(f64, u32)],
    ) -> usize {
        let mut len = 0;
        for &l in leaves {
            let b = &nodes[l];
            if metric.box_dist2(x, &b.lo, &b.hi) > r2 {
                continue;
            }
            for j in b.start as usize..b.end as usize {
                let d2 = metric.dist2(x, &points[j]);
                cand[len] = (d2, j as u32);
                len += (d2 <= r2) as usize;
            }
        }
        len
    }

    /// Order candidates by (squared distance, caller index).
    #[inline(always)]
    fn closer(&self, a: &(f64, u32), b: &(f64, u32)) -> Ordering {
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
    fn finish(&self, buf: &mut Vec<(f64, u32)>, k: usize, sorted: bool) {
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
