//! A kd-tree for k-nearest-neighbour and radius queries, open or periodic, in 1, 2 or 3D.
//!
//! Memory layout (structure of arrays, everything in *tree order*):
//! ```text
//! points: [x_0 x_1 ... x_{n-1}]   coordinates, sorted so that every node owns a contiguous range
//! cols:   the same, axis by axis and leaf by leaf, each leaf padded to `slots` entries with
//!         NaN (for distances to whole blocks of points at once)
//! perm:   [p_0 p_1 ... p_{n-1}]   tree position -> caller's index
//! nodes:  heap layout, node k has children 2k+1 and 2k+2; the leaves are the last level
//!         each node: bounding box [lo, hi] of its points and its range start..end
//! ```
//! The tree is balanced: each node splits its range at the middle, along the widest axis of its
//! points' bounding box, so the shape depends only on `n` and the leaf size (Friedman, Bentley &
//! Finkel 1977, with median splits). Leaves hold between `leafsize / 2` and `leafsize` points.

mod ball;
mod build;
pub(crate) use build::bounds as point_bounds;
mod group;
mod knn;
mod knn_group;
pub mod reuse;

#[cfg(test)]
mod tests;

pub use ball::Neighbours;
pub use knn::KnnSearch;
pub use knn_group::NearScan;

use crate::error::{Result, SphError};
use crate::space::{check_finite, Periodic};

/// Points per block of distances computed at once.
pub(crate) const BLOCK: usize = 8;

/// Default number of points per leaf.
pub const DEFAULT_LEAFSIZE: usize = 16;

/// A node's bounding box and its range of points in tree order.
#[derive(Debug, Clone, Copy)]
pub struct Node<const D: usize> {
    /// Lower corner of the bounding box of the node's points.
    pub lo: [f64; D],
    /// Upper corner.
    pub hi: [f64; D],
    /// First point (tree order).
    pub start: u32,
    /// One past the last point.
    pub end: u32,
}

/// A kd-tree over `n` points in `D` dimensions.
#[derive(Debug, Clone)]
pub struct KdTree<const D: usize> {
    pub(crate) points: Vec<[f64; D]>,
    /// `cols[a * n_leaves * slots + l * slots + t]` = coordinate `a` of leaf `l`'s point `t`.
    pub(crate) cols: Vec<f64>,
    /// Entries per leaf in `cols`, a multiple of [`BLOCK`].
    pub(crate) slots: usize,
    pub(crate) perm: Vec<u32>,
    pub(crate) nodes: Vec<Node<D>>,
    pub(crate) first_leaf: usize,
    pub(crate) periodic: Option<Periodic<D>>,
}

/// Which points to query: the tree's own points (processed in tree order for cache locality) or
/// arbitrary points.
#[derive(Debug, Clone, Copy)]
pub enum Queries<'a, const D: usize> {
    /// The tree's own points; results come back in the caller's original order.
    Own,
    /// Arbitrary query points (wrapped into the box when periodic).
    Points(&'a [[f64; D]]),
}

impl<const D: usize> KdTree<D> {
    /// Build a tree; `boxsize` makes the space periodic (points must lie in `[0, L)`).
    pub fn new(points: &[[f64; D]], boxsize: Option<[f64; D]>, leafsize: usize) -> Result<Self> {
        if points.is_empty() {
            return Err(SphError::invalid("points", "must contain at least one point"));
        }
        if points.len() >= u32::MAX as usize {
            return Err(SphError::invalid("points", "more than 2^32 - 1 points"));
        }
        if leafsize == 0 {
            return Err(SphError::invalid("leafsize", "must be >= 1"));
        }
        check_finite(points, "points")?;
        let periodic = boxsize.map(Periodic::new).transpose()?;
        if let Some(p) = &periodic {
            p.check_inside(points, "points")?;
        }
        Ok(build::build(points, periodic, leafsize))
    }

    /// Move the points (new coordinates in tree order, e.g. after a drift) without rebuilding:
    /// the nodes keep their points and get new bounding boxes, so queries stay exact but slow
    /// down as the boxes grow and overlap ([`KdTree::leaf_volume`] measures it). O(n), no sort.
    pub fn refit(&mut self, points: &[[f64; D]]) -> Result<()> {
        if points.len() != self.points.len() {
            return Err(SphError::invalid(
                "points",
                format!("has {} rows but the tree holds {}", points.len(), self.points.len()),
            ));
        }
        check_finite(points, "points")?;
        if let Some(p) = &self.periodic {
            p.check_inside(points, "points")?;
        }
        build::refit(self, points);
        Ok(())
    }

    /// Sum of the leaves' bounding-box volumes (lengths in 1D, areas in 2D): grows when moved
    /// points ([`KdTree::refit`]) spread the leaves, a measure of when to rebuild.
    pub fn leaf_volume(&self) -> f64 {
        self.nodes[self.first_leaf..]
            .iter()
            .filter(|n| n.end > n.start)
            .map(|n| (0..D).map(|a| n.hi[a] - n.lo[a]).product::<f64>())
            .sum()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: a tree holds at least one point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The periodic box, if any.
    pub fn periodic(&self) -> Option<&Periodic<D>> {
        self.periodic.as_ref()
    }

    /// Points in tree order.
    pub fn points(&self) -> &[[f64; D]] {
        &self.points
    }

    /// Tree position -> caller's index.
    pub fn permutation(&self) -> &[u32] {
        &self.perm
    }

    /// The nodes in heap layout.
    pub fn nodes(&self) -> &[Node<D>] {
        &self.nodes
    }

    /// Whether node `k` is a leaf.
    #[inline(always)]
    pub fn is_leaf(&self, k: usize) -> bool {
        k >= self.first_leaf
    }

    /// Index of the first leaf; leaves are `first_leaf..nodes.len()`.
    pub fn first_leaf(&self) -> usize {
        self.first_leaf
    }

    /// Copy query points, checking them and wrapping them into the periodic box.
    pub(crate) fn prepare_queries(&self, queries: &[[f64; D]]) -> Result<Vec<[f64; D]>> {
        check_finite(queries, "x")?;
        let mut q = queries.to_vec();
        if let Some(p) = &self.periodic {
            q.iter_mut().for_each(|x| p.wrap(x));
        }
        Ok(q)
    }
}

/// Run `$body` with `$m` bound to the tree's metric ([`crate::space::Open`] or its
/// [`Periodic`] box), monomorphised for each.
macro_rules! with_metric {
    ($tree:expr, $m:ident => $body:expr) => {{
        match $tree.periodic {
            Some(p) => {
                let $m = p;
                $body
            }
            None => {
                let $m = $crate::space::Open;
                $body
            }
        }
    }};
}
pub(crate) use with_metric;
