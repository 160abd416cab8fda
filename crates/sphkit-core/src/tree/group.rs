//! Helpers of the per-leaf loops (the hydro loops): per-leaf slices of per-particle data and
//! per-node largest radii. The walks themselves are in `knn_group.rs` (`near_scan_collect`).

use super::KdTree;

impl<const D: usize> KdTree<D> {
    /// Split a per-particle slice (tree order) into one sub-slice per leaf, in leaf order.
    pub fn leaf_slices<'a, T>(&self, mut data: &'a mut [T]) -> Vec<&'a mut [T]> {
        let mut out = Vec::with_capacity(self.nodes.len() - self.first_leaf);
        for leaf in self.first_leaf..self.nodes.len() {
            let len = (self.nodes[leaf].end - self.nodes[leaf].start) as usize;
            let (head, tail) = std::mem::take(&mut data).split_at_mut(len);
            out.push(head);
            data = tail;
        }
        out
    }

    /// Per node, the largest of `radius` (per particle, tree order) over its particles.
    pub fn node_max(&self, radius: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0f64; self.nodes.len()];
        for leaf in self.first_leaf..self.nodes.len() {
            let nd = &self.nodes[leaf];
            out[leaf] =
                radius[nd.start as usize..nd.end as usize].iter().fold(0.0, |m, &r| m.max(r));
        }
        for k in (0..self.first_leaf).rev() {
            out[k] = out[2 * k + 1].max(out[2 * k + 2]);
        }
        out
    }
}
