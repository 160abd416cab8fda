//! Tree construction: recursive median splits along the widest axis, in parallel.

use super::{KdTree, Node, BLOCK};
use crate::space::Periodic;
use rayon::prelude::*;

/// Ranges larger than this are split in parallel.
const PARALLEL_SPLIT: usize = 8192;

pub(super) fn build<const D: usize>(
    points: &[[f64; D]],
    periodic: Option<Periodic<D>>,
    leafsize: usize,
) -> KdTree<D> {
    let n = points.len();
    // fewest levels such that every leaf holds at most `leafsize` points
    let mut depth = 0u32;
    while n.div_ceil(1usize << depth) > leafsize {
        depth += 1;
    }
    // the points and their caller's indices are moved together, in place: the splits read
    // contiguous memory instead of chasing indices, and nothing is copied out afterwards
    let mut sorted = points.to_vec();
    let mut perm: Vec<u32> = (0..n as u32).collect();
    partition(&mut sorted, &mut perm, depth);
    let nodes = node_boxes(&sorted, depth);
    let first_leaf = (1usize << depth) - 1;
    let slots = n.div_ceil(1usize << depth).div_ceil(BLOCK).max(1) * BLOCK;
    let cols = columns(&sorted, &nodes[first_leaf..], slots);
    KdTree { points: sorted, cols, slots, perm, nodes, first_leaf, periodic }
}

/// The same tree over moved points (given in tree order): node ranges and the permutation kept,
/// bounding boxes and coordinate columns recomputed, so every query stays exact.
pub(super) fn refit<const D: usize>(tree: &mut KdTree<D>, points: &[[f64; D]]) {
    let depth = (tree.first_leaf + 1).trailing_zeros();
    tree.points.clear();
    tree.points.extend_from_slice(points);
    tree.nodes = node_boxes(&tree.points, depth);
    tree.cols = columns(&tree.points, &tree.nodes[tree.first_leaf..], tree.slots);
}

/// Reorder the points (and their indices alike) so that each of the `2^levels` leaves owns a
/// contiguous, balanced range.
fn partition<const D: usize>(points: &mut [[f64; D]], index: &mut [u32], levels: u32) {
    let bounds = bounds(points.iter());
    let mut coords = vec![0.0; points.len()];
    split(Work { points, index, coords: &mut coords }, levels, bounds);
}

/// A range of points, their indices and space for their coordinates along one axis (split
/// alongside them, so that the two halves of a split can be worked on in parallel).
struct Work<'a, const D: usize> {
    points: &'a mut [[f64; D]],
    index: &'a mut [u32],
    coords: &'a mut [f64],
}

impl<'a, const D: usize> Work<'a, D> {
    fn split_at(self, mid: usize) -> (Work<'a, D>, Work<'a, D>) {
        let (p0, p1) = self.points.split_at_mut(mid);
        let (i0, i1) = self.index.split_at_mut(mid);
        let (c0, c1) = self.coords.split_at_mut(mid);
        (Work { points: p0, index: i0, coords: c0 }, Work { points: p1, index: i1, coords: c1 })
    }
}

/// [`partition`] of points whose bounding box is `(lo, hi)`: the range is split at its middle
/// along the box's widest axis.
fn split<const D: usize>(mut w: Work<'_, D>, levels: u32, (lo, hi): ([f64; D], [f64; D])) {
    let n = w.points.len();
    if levels == 0 || n <= 1 {
        return;
    }
    let axis = (0..D).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    let mid = n / 2;
    split_at_median(&mut w, axis, mid);
    let (left, right) = w.split_at(mid);
    // (the leaves' boxes are the nodes' business, not the splits')
    let box_of = |w: &Work<'_, D>| match levels {
        1 => (lo, hi),
        _ => bounds(w.points.iter()),
    };
    let boxes = (box_of(&left), box_of(&right));
    if n > PARALLEL_SPLIT {
        rayon::join(|| split(left, levels - 1, boxes.0), || split(right, levels - 1, boxes.1));
    } else {
        split(left, levels - 1, boxes.0);
        split(right, levels - 1, boxes.1);
    }
}

/// Put the `mid` points of smallest coordinate `axis` first (their indices alike): the median
/// value m is selected on a copy of the coordinates, then one Lomuto pass moves every point
/// below m, and as many equal to m as the count needs, to the front, without a branch on the
/// comparison (a partition's branches are coin flips): each point is swapped with the first of
/// those that stay behind, and that boundary advances if it moves forward.
fn split_at_median<const D: usize>(w: &mut Work<'_, D>, axis: usize, mid: usize) {
    let (points, index, coords) = (&mut *w.points, &mut *w.index, &mut *w.coords);
    for (c, p) in coords.iter_mut().zip(points.iter()) {
        *c = p[axis];
    }
    let (below, &mut m, _) = coords.select_nth_unstable_by(mid, f64::total_cmp);
    // the points equal to m that go left: those of the `mid` smallest that are not below m
    let mut equal_left = mid - below.iter().filter(|&&x| x < m).count();
    let mut front = 0;
    for i in 0..points.len() {
        let x = points[i][axis];
        let equal = x == m;
        let left = (x < m) | (equal & (equal_left > 0));
        equal_left -= usize::from(equal & left);
        points.swap(front, i);
        index.swap(front, i);
        front += usize::from(left);
    }
    debug_assert_eq!(front, mid);
}

/// Grow a bounding box to hold `p` (finite: the plain comparisons are single min/max
/// instructions, where `f64::min` also handles NaN).
#[inline(always)]
fn extend<const D: usize>((lo, hi): &mut ([f64; D], [f64; D]), p: &[f64; D]) {
    for a in 0..D {
        lo[a] = if p[a] < lo[a] { p[a] } else { lo[a] };
        hi[a] = if p[a] > hi[a] { p[a] } else { hi[a] };
    }
}

/// The coordinates axis by axis and leaf by leaf: leaf `l` owns `slots` entries of each column
/// (its points, then NaN, which no comparison accepts), so that its distances can be computed
/// in whole blocks of [`BLOCK`].
fn columns<const D: usize>(points: &[[f64; D]], leaves: &[Node<D>], slots: usize) -> Vec<f64> {
    let stride = leaves.len() * slots;
    let mut cols = vec![f64::NAN; D * stride];
    cols.par_chunks_mut(slots).enumerate().for_each(|(c, chunk)| {
        let (a, leaf) = (c / leaves.len(), &leaves[c % leaves.len()]);
        for (v, p) in chunk.iter_mut().zip(&points[leaf.start as usize..leaf.end as usize]) {
            *v = p[a];
        }
    });
    cols
}

/// Bounding box of some points (inverted, +inf..-inf, when there are none).
pub(crate) fn bounds<'a, const D: usize>(
    pts: impl Iterator<Item = &'a [f64; D]>,
) -> ([f64; D], [f64; D]) {
    let mut bounds = ([f64::INFINITY; D], [f64::NEG_INFINITY; D]);
    for p in pts {
        extend(&mut bounds, p);
    }
    bounds
}

/// Ranges and bounding boxes of all nodes, leaves first, then each level from its children.
fn node_boxes<const D: usize>(points: &[[f64; D]], depth: u32) -> Vec<Node<D>> {
    let count = (1usize << (depth + 1)) - 1;
    let empty = Node { lo: [0.0; D], hi: [0.0; D], start: 0, end: 0 };
    let mut nodes = vec![empty; count];
    // ranges top-down: node k's range is split at its middle between 2k+1 and 2k+2
    nodes[0].end = points.len() as u32;
    for k in 0..(1usize << depth) - 1 {
        let (s, e) = (nodes[k].start, nodes[k].end);
        let mid = s + (e - s) / 2;
        nodes[2 * k + 1].start = s;
        nodes[2 * k + 1].end = mid;
        nodes[2 * k + 2].start = mid;
        nodes[2 * k + 2].end = e;
    }
    // boxes bottom-up
    for level in (0..=depth).rev() {
        let first = (1usize << level) - 1;
        let (upper, lower) = nodes.split_at_mut((1usize << (level + 1)) - 1);
        let this_level = &mut upper[first..];
        if level == depth {
            this_level.par_iter_mut().for_each(|node| {
                let (lo, hi) = bounds(points[node.start as usize..node.end as usize].iter());
                node.lo = lo;
                node.hi = hi;
            });
        } else {
            this_level.par_iter_mut().enumerate().for_each(|(j, node)| {
                let (l, r) = (&lower[2 * j], &lower[2 * j + 1]);
                for a in 0..D {
                    node.lo[a] = l.lo[a].min(r.lo[a]);
                    node.hi[a] = l.hi[a].max(r.hi[a]);
                }
            });
        }
    }
    nodes
}
