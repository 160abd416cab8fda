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
    // partition (point, index) records rather than indices into the points: the splits then
    // read contiguous memory instead of chasing indices
    let mut records: Vec<([f64; D], u32)> =
        points.par_iter().enumerate().map(|(i, &p)| (p, i as u32)).collect();
    partition(&mut records, depth);
    let sorted: Vec<[f64; D]> = records.par_iter().map(|r| r.0).collect();
    let perm: Vec<u32> = records.par_iter().map(|r| r.1).collect();
    drop(records);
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

/// Reorder the records so that each of the `2^levels` leaves owns a contiguous, balanced range.
fn partition<const D: usize>(records: &mut [([f64; D], u32)], levels: u32) {
    if levels == 0 || records.len() <= 1 {
        return;
    }
    let (lo, hi) = bounds(records.iter().map(|r| &r.0));
    let axis = (0..D).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    let mid = records.len() / 2;
    // coordinates are finite (checked), so the plain comparison is a total order
    records.select_nth_unstable_by(mid, |a, b| {
        a.0[axis].partial_cmp(&b.0[axis]).unwrap_or(std::cmp::Ordering::Equal)
    });
    let (left, right) = records.split_at_mut(mid);
    if left.len() + right.len() > PARALLEL_SPLIT {
        rayon::join(|| partition(left, levels - 1), || partition(right, levels - 1));
    } else {
        partition(left, levels - 1);
        partition(right, levels - 1);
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
fn bounds<'a, const D: usize>(pts: impl Iterator<Item = &'a [f64; D]>) -> ([f64; D], [f64; D]) {
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for p in pts {
        for a in 0..D {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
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
