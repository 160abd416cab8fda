//! The last tree of the caller-order front end ([`crate::sph`]), kept for the next call on the
//! same points: `h = smoothing_length(pos)` then `density(pos, m, h)` builds one tree, as a
//! snapshot analysis that keeps its tree does (pynbody keeps one per snapshot). A call reuses
//! the tree only when its points are bit for bit those the tree holds (every coordinate is
//! compared, so arrays changed in place are caught), with the same box and leaf size; any
//! other call builds a new tree, which replaces the kept one.

use super::KdTree;
use crate::error::Result;
use rayon::prelude::*;
use std::any::Any;
use std::sync::{Arc, Mutex};

/// The kept tree and the leaf size it was built with.
struct Kept {
    tree: Arc<dyn Any + Send + Sync>,
    leafsize: usize,
}

static LAST: Mutex<Option<Kept>> = Mutex::new(None);

/// A tree of `points` (caller's order): the kept one where it holds exactly these points,
/// else a new one (then kept).
pub fn shared_tree<const D: usize>(
    points: &[[f64; D]],
    boxsize: Option<[f64; D]>,
    leafsize: usize,
) -> Result<Arc<KdTree<D>>> {
    if let Some(tree) = kept::<D>(leafsize) {
        if holds_exactly(&tree, points, boxsize) {
            return Ok(tree);
        }
    }
    // free the kept tree before building its successor (else both are held at the peak)
    forget();
    let tree = Arc::new(KdTree::new(points, boxsize, leafsize)?);
    let kept: Arc<dyn Any + Send + Sync> = tree.clone();
    *lock() = Some(Kept { tree: kept, leafsize });
    Ok(tree)
}

/// Drop the kept tree (its memory: about 60 bytes per point in 3D).
pub fn forget() {
    *lock() = None;
}

/// The kept tree, if it is one of dimension `D` and leaf size `leafsize`.
fn kept<const D: usize>(leafsize: usize) -> Option<Arc<KdTree<D>>> {
    let guard = lock();
    let k = guard.as_ref().filter(|k| k.leafsize == leafsize)?;
    k.tree.clone().downcast::<KdTree<D>>().ok()
}

/// The lock, whether or not a panic elsewhere poisoned it (the tree inside stays valid).
fn lock() -> std::sync::MutexGuard<'static, Option<Kept>> {
    LAST.lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether `tree` was built from exactly `points` (bitwise, in the caller's order) in `boxsize`.
fn holds_exactly<const D: usize>(
    tree: &KdTree<D>,
    points: &[[f64; D]],
    boxsize: Option<[f64; D]>,
) -> bool {
    let same_box = match (tree.periodic(), boxsize) {
        (None, None) => true,
        (Some(p), Some(b)) => (0..D).all(|a| p.length[a].to_bits() == b[a].to_bits()),
        _ => false,
    };
    let bits = |x: &[f64; D]| x.map(f64::to_bits);
    same_box
        && tree.len() == points.len()
        && tree
            .points()
            .par_iter()
            .zip(tree.permutation().par_iter())
            .with_min_len(4096)
            .all(|(x, &i)| bits(x) == bits(&points[i as usize]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| [next(), next(), next()]).collect()
    }

    #[test]
    fn the_same_points_reuse_the_tree_and_any_change_builds_a_new_one() {
        // one test, so that no other test of this module races for the kept tree
        let mut pts = points(500, 1);
        let a = shared_tree(&pts, None, 8).unwrap();
        let b = shared_tree(&pts.clone(), None, 8).unwrap();
        assert!(Arc::ptr_eq(&a, &b), "equal points (another buffer) reuse the tree");
        // one coordinate changed by one ulp
        pts[317][1] = f64::from_bits(pts[317][1].to_bits() + 1);
        let c = shared_tree(&pts, None, 8).unwrap();
        assert!(!Arc::ptr_eq(&b, &c));
        assert_eq!(c.points().iter().filter(|x| x[1] == pts[317][1]).count(), 1);
        // another box, another leaf size, a point more, another dimension
        let d = shared_tree(&pts, Some([1.0; 3]), 8).unwrap();
        assert!(!Arc::ptr_eq(&c, &d));
        let e = shared_tree(&pts, Some([1.0; 3]), 16).unwrap();
        assert!(!Arc::ptr_eq(&d, &e));
        pts.push([0.5; 3]);
        let f = shared_tree(&pts, Some([1.0; 3]), 16).unwrap();
        assert_eq!(f.len(), 501);
        let flat: Vec<[f64; 2]> = pts.iter().map(|x| [x[0], x[1]]).collect();
        let g = shared_tree(&flat, Some([1.0; 2]), 16).unwrap();
        assert_eq!(g.len(), 501);
        // a permutation of the same points is another input order: a new tree
        let mut swapped = flat.clone();
        swapped.swap(0, 1);
        let s = shared_tree(&swapped, Some([1.0; 2]), 16).unwrap();
        assert!(!Arc::ptr_eq(&g, &s));
        forget();
        assert!(kept::<2>(16).is_none());
    }
}
