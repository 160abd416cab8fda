//! k nearest neighbours of many points at once, in batches (the group search of Gadget-like
//! codes, Springel 2005, MNRAS 364, 1105, sec. 4; here for kNN). A batch is a leaf's own points,
//! or up to [`BATCH`] query points that fall in the same leaf (queries are sorted by leaf first).
//!
//! For each batch: its points' k-th neighbour distance is estimated from the density of a node
//! near its leaf, one tree walk collects the leaves within `reach` (that estimate, enlarged) of
//! the batch's box, and each point then scans only those leaves:
//! 1. with a guess, `GUESS` times the k-th distance of the nearest point of the batch already
//!    done (a ball holding at least k points holds the k nearest and all their ties);
//! 2. failing that, with the whole reach;
//! 3. failing that too (the estimate was too small), by a search of the whole tree, after which
//!    the reach grows for the rest of the batch.
//!
//! Batches much wider than their reach, with too many candidate leaves, or whose reach would
//! have to grow too far, are searched point by point ([`KdTree::search`]).
//! The answer is exact at every step, so it does not depend on the estimates, on the order of
//! the batches or on the threads. Distances to the candidate leaves' boxes and to their points
//! are computed for blocks at once, from coordinates stored axis by axis and leaf by leaf, so
//! that they vectorise (an AVX2 build is chosen at run time where the CPU has it); they round
//! exactly as the one-point distances do.

use super::{with_metric, KdTree, KnnSearch, BLOCK};
use crate::parallel::with_avx2;
use crate::space::{fmax, Metric};
use rayon::prelude::*;

/// The guessed k-th distance of a point of a leaf: this times that of the nearest point done.
const GUESS: f64 = 1.1;
/// A leaf's search reaches this times its estimated k-th neighbour distance.
const REACH: f64 = 1.25;

/// Most query points searched together.
const BATCH: usize = 32;
/// A batch whose reach would grow beyond this times its estimate is searched point by point.
const WIDEST: f64 = 4.0;
/// So is a batch whose box is wider than this times its reach.
const SPREAD: f64 = 2.0;
/// And one with more candidate leaves than this.
const MAX_LEAVES: usize = 192;
/// Leaves whose points share one collection of candidate leaves in
/// [`KdTree::within_each_own_leaf`] (a parent's two leaves).
const GROUP: usize = 2;

/// Where a batch's results go: tree positions from a first one, or a list of query numbers.
enum Ids<'a> {
    From(usize),
    List(&'a [u32]),
}

impl Ids<'_> {
    #[inline(always)]
    fn get(&self, t: usize) -> usize {
        match self {
            Ids::From(first) => first + t,
            Ids::List(ids) => ids[t] as usize,
        }
    }
}

/// Points searched together: a leaf's own points, or query points that fall in one leaf.
struct Batch<'a, const D: usize> {
    /// The leaf (node number) whose neighbourhood sets the density estimate.
    leaf: usize,
    /// Bounding box of the points.
    lo: [f64; D],
    hi: [f64; D],
    points: &'a [[f64; D]],
    ids: Ids<'a>,
}

/// Scratch of [`KdTree::near_scan`]: candidate leaves and points, per thread.
pub struct NearScan<const D: usize>(Group<D>);

impl<const D: usize> Default for NearScan<D> {
    fn default() -> Self {
        NearScan(Group::new(1, false))
    }
}

/// Query points sorted by leaf: `order[i]` is the query at sorted position `i`, `sorted[i]`
/// its coordinates; `batches` are `(leaf number, start, end)` in sorted positions.
struct QueryBatches<const D: usize> {
    order: Vec<u32>,
    sorted: Vec<[f64; D]>,
    batches: Vec<(usize, usize, usize)>,
}

/// Per-thread state of the grouped search.
struct Group<const D: usize> {
    search: KnnSearch<D>,
    stack: Vec<usize>,
    /// Candidate leaves: their numbers (0 = the first leaf), first points and boxes.
    leaf: Vec<u32>,
    start: Vec<u32>,
    lo: [Vec<f64>; D],
    hi: [Vec<f64>; D],
    /// Per candidate leaf, the periodic image shift that serves every pair of a batch point
    /// and a leaf point ([`Metric::shift`]; zero in an open box, and where there is none).
    shift: [Vec<f64>; D],
    /// The candidate leaves without one shift (rare: boxes half a period apart).
    straddle: Vec<u32>,
    /// Squared distance from the current point to each candidate leaf's box.
    box_d2: Vec<f64>,
    /// Candidate leaves near the current point.
    near: Vec<u32>,
    /// Candidate slots: every point of the candidate leaves, plus one block.
    cand: Vec<(f64, u32)>,
}

impl<const D: usize> Group<D> {
    fn new(k: usize, sorted: bool) -> Self {
        let mut search = KnnSearch::new(k);
        search.sorted = sorted;
        Group {
            search,
            stack: Vec::with_capacity(64),
            leaf: Vec::new(),
            start: Vec::new(),
            lo: std::array::from_fn(|_| Vec::new()),
            hi: std::array::from_fn(|_| Vec::new()),
            shift: std::array::from_fn(|_| Vec::new()),
            straddle: Vec::new(),
            box_d2: Vec::new(),
            near: Vec::new(),
            cand: Vec::new(),
        }
    }
}

impl<const D: usize> KdTree<D> {
    /// For every own point `i` (tree position), in parallel and in tree order, call
    /// `f(i, neighbours)` with its `k` nearest `(squared distance, tree position)`, nearest
    /// first, ties by caller index. `k` must be in `1..=n` (see [`KdTree::check_k`]).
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
                || Group::new(k, sorted),
                |g, leaf| {
                    let batch = self.leaf_batch(leaf);
                    with_avx2(#[inline(always)] || self.knn_batch(metric, &batch, g, &f))
                },
            )
        });
    }

    /// For every query point `q` (already wrapped into a periodic box), in parallel, call
    /// `f(q, neighbours)` with its `k` nearest `(squared distance, tree position)`, sorted as
    /// [`KdTree::knn_each_own`] sorts them. The queries are put in order of the leaf they fall
    /// in and searched in batches of up to [`BATCH`] from the same leaf.
    pub fn knn_each_query(
        &self,
        queries: &[[f64; D]],
        k: usize,
        f: impl Fn(usize, &[(f64, u32)]) + Sync,
    ) {
        let QueryBatches { order, sorted, batches } = self.query_batches(queries);
        with_metric!(self, metric => {
            batches.par_iter().with_min_len(8).for_each_init(
                || Group::new(k, true),
                |g, &(l, s, e)| {
                    let batch = self.query_batch(l, &sorted[s..e], &order[s..e]);
                    with_avx2(#[inline(always)] || self.knn_batch(metric, &batch, g, &f))
                },
            )
        });
    }

    /// The batch of the own points of `count` consecutive leaves from `leaf` (fewer at the
    /// tree's end), in the box of their boxes.
    fn leaves_batch(&self, leaf: usize, count: usize) -> Batch<'_, D> {
        let last = (leaf + count).min(self.nodes.len());
        let (mut lo, mut hi) = (self.nodes[leaf].lo, self.nodes[leaf].hi);
        for nd in &self.nodes[leaf + 1..last] {
            for a in 0..D {
                lo[a] = lo[a].min(nd.lo[a]);
                hi[a] = hi[a].max(nd.hi[a]);
            }
        }
        let (start, end) = (self.nodes[leaf].start as usize, self.nodes[last - 1].end as usize);
        Batch { leaf, lo, hi, points: &self.points[start..end], ids: Ids::From(start) }
    }

    /// The batch of a leaf's own points.
    fn leaf_batch(&self, leaf: usize) -> Batch<'_, D> {
        self.leaves_batch(leaf, 1)
    }

    /// Query points sorted by the leaf they fall in, cut into batches of at most [`BATCH`].
    fn query_batches(&self, queries: &[[f64; D]]) -> QueryBatches<D> {
        let n_leaves = self.nodes.len() - self.first_leaf;
        let home: Vec<u32> = with_metric!(self, metric => {
            queries.par_iter().map(|x| (self.home_leaf(metric, x) - self.first_leaf) as u32).collect()
        });
        // counting sort of the queries by leaf
        let mut offsets = vec![0usize; n_leaves + 1];
        for &l in &home {
            offsets[l as usize + 1] += 1;
        }
        for l in 0..n_leaves {
            offsets[l + 1] += offsets[l];
        }
        let mut order = vec![0u32; queries.len()];
        let mut next = offsets.clone();
        for (q, &l) in home.iter().enumerate() {
            order[next[l as usize]] = q as u32;
            next[l as usize] += 1;
        }
        let sorted: Vec<[f64; D]> = order.par_iter().map(|&q| queries[q as usize]).collect();
        let offsets = &offsets;
        let batches = (0..n_leaves)
            .flat_map(|l| {
                (offsets[l]..offsets[l + 1])
                    .step_by(BATCH)
                    .map(move |s| (l, s, (s + BATCH).min(offsets[l + 1])))
            })
            .collect();
        QueryBatches { order, sorted, batches }
    }

    /// The batch of query `points` (numbers `ids`) that fall in leaf number `l`.
    fn query_batch<'a>(&self, l: usize, points: &'a [[f64; D]], ids: &'a [u32]) -> Batch<'a, D> {
        let mut lo = points[0];
        let mut hi = points[0];
        for p in points {
            for a in 0..D {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        Batch { leaf: self.first_leaf + l, lo, hi, points, ids: Ids::List(ids) }
    }

    /// Radius queries of arbitrary points (already wrapped into a periodic box), in batches by
    /// leaf: returns, in batch order, what `row(out, q, within)` made of each batch's queries
    /// `q` with every tree point within `radius(q)`, and the order of the queries (computed row
    /// -> query number).
    pub(super) fn within_each_query<R: Send>(
        &self,
        queries: &[[f64; D]],
        radius: impl Fn(usize) -> f64 + Sync,
        init: impl Fn() -> R + Sync,
        row: impl Fn(&mut R, usize, &[(f64, u32)]) + Sync,
    ) -> (Vec<R>, Vec<u32>) {
        let QueryBatches { order, sorted, batches } = self.query_batches(queries);
        let out = with_metric!(self, metric => {
            batches
                .par_iter()
                .map_init(
                    || Group::new(1, false),
                    |g, &(l, s, e)| {
                        let mut out = init();
                        let batch = self.query_batch(l, &sorted[s..e], &order[s..e]);
                        let mut f = |q, nb: &[(f64, u32)]| row(&mut out, q, nb);
                        with_avx2(
                            #[inline(always)]
                            || self.within_batch(metric, &batch, &radius, g, &mut f),
                        );
                        out
                    },
                )
                .collect()
        });
        (out, order)
    }

    /// The leaf whose box `x` is nearest to, by a descent that takes the nearer child.
    fn home_leaf<M: Metric<D>>(&self, metric: M, x: &[f64; D]) -> usize {
        let mut node = 0;
        while !self.is_leaf(node) {
            let (l, r) = (2 * node + 1, 2 * node + 2);
            let dl = metric.box_dist2(x, &self.nodes[l].lo, &self.nodes[l].hi);
            let dr = metric.box_dist2(x, &self.nodes[r].lo, &self.nodes[r].hi);
            node = if dl <= dr { l } else { r };
        }
        node
    }

    /// The kNN of every point of one batch (see the module's documentation).
    #[inline(always)]
    fn knn_batch<M: Metric<D>>(
        &self,
        metric: M,
        batch: &Batch<'_, D>,
        g: &mut Group<D>,
        f: &impl Fn(usize, &[(f64, u32)]),
    ) {
        let Some(first) = batch.points.first() else {
            return;
        };
        let k = g.search.k;
        g.search.prev = None;
        let estimate = match self.reach_estimate(batch.leaf, k) {
            Some(r) => r,
            None => {
                // no volume to estimate a density from (duplicates, points on a plane): one
                // exact search sets the scale
                self.search(metric, first, &mut g.search);
                g.search.buf[k - 1].0.sqrt() * REACH
            }
        };
        let mut reach = estimate;
        // a batch much wider than its points' neighbourhoods (a big sparse leaf) gains
        // nothing from a common list: search point by point
        let diameter2 = metric.box_box_dist2((&batch.lo, &batch.lo), (&batch.hi, &batch.hi));
        let wide = diameter2 > (SPREAD * reach) * (SPREAD * reach);
        if !wide {
            self.collect_leaves(metric, batch, reach, g);
        }
        // (point, k-th distance) of the batch's points done so far
        let mut done: [([f64; D], f64); BATCH] = [([0.0; D], 0.0); BATCH];
        let mut n_done = 0;
        // set when the batch's neighbourhood holds too many leaves (a big sparse leaf beside
        // dense ones), or its reach would have to grow too far: search point by point
        let mut alone = wide || g.start.len() > MAX_LEAVES;
        for (t, x) in batch.points.iter().enumerate() {
            let s = &mut g.search;
            if alone {
                self.search(metric, x, s);
            } else {
                let mut guess = reach;
                let mut near2 = f64::INFINITY;
                for (q, dk) in &done[..n_done] {
                    let d2 = metric.dist2(x, q);
                    if d2 < near2 {
                        (near2, guess) = (d2, (dk * GUESS).min(reach));
                    }
                }
                self.box_distances(metric, x, g);
                let mut len = 0;
                if guess < reach {
                    len = self.scan(metric, x, g, guess * guess);
                }
                if len < k {
                    len = self.scan(metric, x, g, reach * reach);
                }
                let s = &mut g.search;
                if len >= k {
                    s.buf.clear();
                    s.buf.extend_from_slice(&g.cand[..len]);
                    self.finish(&mut s.buf, k, s.sorted);
                } else {
                    // fewer than k points within the reach: search the tree for this one, and
                    // widen the reach for the rest of the batch (unless that is far wider)
                    self.search(metric, x, s);
                    let wider = s.buf[k - 1].0.sqrt() * REACH;
                    if wider > WIDEST * estimate || g.start.len() > MAX_LEAVES {
                        alone = true;
                    } else {
                        reach = reach.max(wider);
                        self.collect_leaves(metric, batch, reach, g);
                        alone = g.start.len() > MAX_LEAVES;
                    }
                }
            }
            let s = &mut g.search;
            let dk = s.buf[k - 1].0.sqrt();
            s.prev = Some((*x, dk));
            if n_done < BATCH {
                done[n_done] = (*x, dk);
                n_done += 1;
            }
            f(batch.ids.get(t), &s.buf);
        }
    }

    /// An estimate of the k-th neighbour distance in leaf `leaf`, enlarged by [`REACH`]: from
    /// the mean density of its smallest ancestor holding `4k` points (or the root),
    /// `n / V_box = k / (V_D d_k^D)`. `None` when that box has no volume.
    pub(super) fn reach_estimate(&self, leaf: usize, k: usize) -> Option<f64> {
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

    /// The leaves within `reach` of the batch's box, into `g`.
    fn collect_leaves<M: Metric<D>>(
        &self,
        metric: M,
        batch: &Batch<'_, D>,
        reach: f64,
        g: &mut Group<D>,
    ) {
        self.collect_leaves_with(metric, batch, reach, None, g)
    }

    /// As [`KdTree::collect_leaves`], with the reach at each node raised to `node_reach[node]`
    /// when given (the largest interaction radius of the node's points: scatter neighbours).
    fn collect_leaves_with<M: Metric<D>>(
        &self,
        metric: M,
        batch: &Batch<'_, D>,
        reach: f64,
        node_reach: Option<&[f64]>,
        g: &mut Group<D>,
    ) {
        g.leaf.clear();
        g.start.clear();
        for a in 0..D {
            g.lo[a].clear();
            g.hi[a].clear();
            g.shift[a].clear();
        }
        g.straddle.clear();
        g.stack.clear();
        g.stack.push(0);
        while let Some(node) = g.stack.pop() {
            let b = &self.nodes[node];
            let r = node_reach.map_or(reach, |nr| reach.max(nr[node]));
            // a hair wider than the reach, so that rounding cannot drop a leaf at the edge
            let r2 = (r * (1.0 + 1e-9)) * (r * (1.0 + 1e-9));
            if metric.box_box_dist2((&batch.lo, &batch.hi), (&b.lo, &b.hi)) > r2 {
                continue;
            }
            if self.is_leaf(node) {
                let mut straddles = false;
                for a in 0..D {
                    let s = metric.shift(a, batch.lo[a] - b.hi[a], batch.hi[a] - b.lo[a]);
                    straddles |= s.is_none();
                    g.lo[a].push(b.lo[a]);
                    g.hi[a].push(b.hi[a]);
                    g.shift[a].push(s.unwrap_or(0.0));
                }
                if straddles {
                    g.straddle.push(g.leaf.len() as u32);
                }
                g.leaf.push((node - self.first_leaf) as u32);
                g.start.push(b.start);
            } else {
                g.stack.push(2 * node + 2);
                g.stack.push(2 * node + 1);
            }
        }
        g.box_d2.resize(g.start.len(), 0.0);
        g.near.resize(g.start.len(), 0);
        let slots = g.start.len() * self.slots;
        if g.cand.len() < slots {
            g.cand.resize(slots, (0.0, 0));
        }
    }

    /// Squared distance from `x` (a point of the batch the leaves were collected for) to
    /// every candidate leaf's box, into `g.box_d2` (vectorised). With the leaf's shift `s`, the
    /// separations from x to the box's points lie between `(x - hi) + s` and `(x - lo) + s`
    /// (rounding is monotone), so the gap never exceeds the distance to any of them.
    #[inline(always)]
    fn box_distances<M: Metric<D>>(&self, metric: M, x: &[f64; D], g: &mut Group<D>) {
        let n = g.start.len();
        let out = &mut g.box_d2[..n];
        out.fill(0.0);
        for a in 0..D {
            let (lo, hi, s) = (&g.lo[a][..n], &g.hi[a][..n], &g.shift[a][..n]);
            for l in 0..n {
                let d = fmax(fmax((x[a] - hi[l]) + s[l], -((x[a] - lo[l]) + s[l])), 0.0);
                out[l] += d * d;
            }
        }
        for &l in &g.straddle {
            let l = l as usize;
            let (lo, hi) =
                (std::array::from_fn(|a| g.lo[a][l]), std::array::from_fn(|a| g.hi[a][l]));
            out[l] = metric.box_dist2(x, &lo, &hi);
        }
    }

    /// Every point of the candidate leaves within `r2` of `x`, into `g.cand`; returns how many.
    /// The leaves whose boxes lie within `r2` are listed first; their distances are computed a
    /// block at a time, and every one is written while the length advances only for those
    /// inside: no branch depends on the data.
    #[inline(always)]
    fn scan<M: Metric<D>>(&self, metric: M, x: &[f64; D], g: &mut Group<D>, r2: f64) -> usize {
        let stride = (self.nodes.len() - self.first_leaf) * self.slots;
        let cols: [&[f64]; D] = std::array::from_fn(|a| &self.cols[a * stride..(a + 1) * stride]);
        let n_leaves = g.start.len();
        let near = &mut g.near[..n_leaves];
        let mut n_near = 0;
        for l in 0..n_leaves {
            near[n_near] = l as u32;
            n_near += (g.box_d2[l] <= r2) as usize;
        }
        let cand = &mut g.cand[..];
        let mut len = 0;
        for &l in &near[..n_near] {
            let (first, start) = (g.leaf[l as usize] as usize * self.slots, g.start[l as usize]);
            let shift = leaf_shift((&g.straddle, &g.shift), l as usize);
            for b in (0..self.slots).step_by(BLOCK) {
                let d2 = leaf_block_d2(metric, &cols, x, shift, first + b);
                assert!(len + BLOCK <= cand.len());
                for t in 0..BLOCK {
                    // SAFETY: len + t < len + BLOCK <= cand.len(), checked above
                    unsafe { *cand.get_unchecked_mut(len) = (d2[t], start + (b + t) as u32) };
                    len += (d2[t] <= r2) as usize;
                }
            }
        }
        len
    }

    /// Radius queries of the tree's own points, a leaf at a time: for each leaf `l` (in tree
    /// order, grouped in chunks), call `row(i, within)` for each of its points `i` with every
    /// point within `radius(i)` of it, `(squared distance, tree position)` in no particular
    /// order. One walk per leaf collects the leaves within the largest radius of its points.
    pub(crate) fn within_each_own_leaf<R: Send>(
        &self,
        radius: impl Fn(usize) -> f64 + Sync,
        leaves_per_chunk: usize,
        init: impl Fn() -> R + Sync,
        row: impl Fn(&mut R, usize, &[(f64, u32)]) + Sync,
    ) -> Vec<R> {
        let n_leaves = self.nodes.len() - self.first_leaf;
        // whole groups per chunk, so that no group straddles two
        let leaves_per_chunk = leaves_per_chunk.div_ceil(GROUP) * GROUP;
        with_metric!(self, metric => {
            (0..n_leaves.div_ceil(leaves_per_chunk))
                .into_par_iter()
                .map_init(
                    || Group::new(1, false),
                    |g, c| {
                        let mut out = init();
                        let first = self.first_leaf + c * leaves_per_chunk;
                        let leaves = first..(first + leaves_per_chunk).min(self.nodes.len());
                        for leaf in leaves.step_by(GROUP) {
                            with_avx2(
                                #[inline(always)]
                                || {
                                    let mut f = inline_row(#[inline(always)] |i, nb: &[(f64, u32)]| row(&mut out, i, nb));
                                    let batch = self.leaves_batch(leaf, GROUP);
                                    self.within_batch(metric, &batch, &radius, g, &mut f)
                                },
                            );
                        }
                        out
                    },
                )
                .collect()
        })
    }

    /// The points within their radii (`radius(id)`) of every point of one batch, to
    /// `f(id, within)`: one walk for the largest radius, then one scan per point.
    #[inline(always)]
    fn within_batch<M: Metric<D>>(
        &self,
        metric: M,
        batch: &Batch<'_, D>,
        radius: &impl Fn(usize) -> f64,
        g: &mut Group<D>,
        f: &mut impl FnMut(usize, &[(f64, u32)]),
    ) {
        let ids = (0..batch.points.len()).map(|t| batch.ids.get(t));
        let reach = ids.map(radius).fold(0.0, f64::max);
        self.collect_leaves(metric, batch, reach, g);
        for (t, x) in batch.points.iter().enumerate() {
            let id = batch.ids.get(t);
            let r = radius(id);
            self.box_distances(metric, x, g);
            let len = self.scan(metric, x, g, r * r);
            f(id, &g.cand[..len]);
        }
    }

    /// Gather loops elsewhere (the hydro loops): collect into `s` the leaves within `reach` of
    /// the points `members` of leaf `leaf` (tree positions; their bounding box), or within
    /// `node_reach[node]` for a node on the way when given. Passing only the points that will
    /// be queried (the active ones) collects fewer leaves, and the same for those.
    pub fn near_scan_collect<M: Metric<D>>(
        &self,
        metric: M,
        leaf: usize,
        members: impl Iterator<Item = usize>,
        reach: f64,
        node_reach: Option<&[f64]>,
        s: &mut NearScan<D>,
    ) {
        let (mut lo, mut hi) = ([f64::INFINITY; D], [f64::NEG_INFINITY; D]);
        for i in members {
            for a in 0..D {
                lo[a] = lo[a].min(self.points[i][a]);
                hi[a] = hi[a].max(self.points[i][a]);
            }
        }
        let batch = Batch { leaf, lo, hi, points: &[], ids: Ids::From(0) };
        self.collect_leaves_with(metric, &batch, reach, node_reach, &mut s.0);
    }

    /// For the leaves collected in `s`: call `f(j, d2)` for every point `j` (tree position) of
    /// each leaf `l` whose squared distance `d2` from `x` is below `reach(l)^2`, where
    /// `reach(l) = max(r, node_reach[l])` (leaves whose boxes are that far are skipped), in the
    /// order of the walk and of the points in each leaf. Distances are computed a block at a
    /// time (vectorised); the callback decides on each pair.
    #[inline(always)]
    pub fn near_pairs<M: Metric<D>>(
        &self,
        metric: M,
        x: &[f64; D],
        r: f64,
        node_reach: &[f64],
        s: &mut NearScan<D>,
        mut f: impl FnMut(usize, f64),
    ) {
        let g = &mut s.0;
        self.box_distances(metric, x, g);
        let stride = (self.nodes.len() - self.first_leaf) * self.slots;
        let cols: [&[f64]; D] = std::array::from_fn(|a| &self.cols[a * stride..(a + 1) * stride]);
        for l in 0..g.start.len() {
            let leaf = g.leaf[l] as usize;
            let reach = r.max(node_reach[self.first_leaf + leaf]);
            let r2 = reach * reach;
            if g.box_d2[l] >= r2 {
                continue;
            }
            let (first, start) = (leaf * self.slots, g.start[l] as usize);
            let shift = leaf_shift((&g.straddle, &g.shift), l);
            for b in (0..self.slots).step_by(BLOCK) {
                let d2 = leaf_block_d2(metric, &cols, x, shift, first + b);
                let mut inside = 0u32;
                for t in 0..BLOCK {
                    inside |= ((d2[t] < r2) as u32) << t;
                }
                while inside != 0 {
                    let t = inside.trailing_zeros() as usize;
                    f(start + b + t, d2[t]);
                    inside &= inside - 1;
                }
            }
        }
    }

    /// The points of the leaves collected in `s` within `r2` of `x`: `(squared distance, tree
    /// position)` in the order of the tree walk, then of the points in each leaf (the order a
    /// walk visiting them one by one would give). Vectorised like the kNN scan; wrap the caller
    /// in [`crate::parallel::with_avx2`] for the AVX2 build.
    #[inline(always)]
    pub fn near_scan<'s, M: Metric<D>>(
        &self,
        metric: M,
        x: &[f64; D],
        r2: f64,
        s: &'s mut NearScan<D>,
    ) -> &'s [(f64, u32)] {
        self.box_distances(metric, x, &mut s.0);
        let len = self.scan(metric, x, &mut s.0, r2);
        &s.0.cand[..len]
    }
}

/// A row callback, as a closure that its attribute can inline into the caller (attributes on
/// closures are allowed only in argument position).
#[inline(always)]
fn inline_row<F: FnMut(usize, &[(f64, u32)])>(f: F) -> F {
    f
}

/// The periodic shifts of candidate leaf `l`, where one serves each axis (`straddle`: the
/// leaves without, nearly always none).
#[inline(always)]
fn leaf_shift<const D: usize>(
    (straddle, shift): (&[u32], &[Vec<f64>; D]),
    l: usize,
) -> Option<[f64; D]> {
    (!straddle.contains(&(l as u32))).then(|| std::array::from_fn(|a| shift[a][l]))
}

/// [`block_d2`] of a leaf's block, with the leaf's shifts where one serves each axis
/// ([`leaf_shift`]): the same values without a branch per point.
#[inline(always)]
fn leaf_block_d2<M: Metric<D>, const D: usize>(
    metric: M,
    cols: &[&[f64]; D],
    x: &[f64; D],
    shift: Option<[f64; D]>,
    at: usize,
) -> [f64; BLOCK] {
    let Some(s) = shift else {
        return block_d2(metric, cols, x, at);
    };
    let mut d2 = [0.0f64; BLOCK];
    for a in 0..D {
        let col = &cols[a][at..at + BLOCK];
        for t in 0..BLOCK {
            let d = (x[a] - col[t]) + s[a];
            d2[t] += d * d;
        }
    }
    d2
}

/// Squared distances from `x` to the [`BLOCK`] points at `at` of the coordinate columns, summed
/// axis by axis in the order of [`Metric::dist2`] (so they round the same).
#[inline(always)]
fn block_d2<M: Metric<D>, const D: usize>(
    metric: M,
    cols: &[&[f64]; D],
    x: &[f64; D],
    at: usize,
) -> [f64; BLOCK] {
    let mut d2 = [0.0f64; BLOCK];
    for a in 0..D {
        let col = &cols[a][at..at + BLOCK];
        for t in 0..BLOCK {
            let d = metric.sep(a, x[a], col[t]);
            d2[t] += d * d;
        }
    }
    d2
}
