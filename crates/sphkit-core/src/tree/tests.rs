//! Tree tests: every query against a brute-force twin, over random, clustered, duplicated and
//! lattice points, open and periodic, in 1, 2 and 3D.

use super::*;
use crate::space::{Metric, Open};
use proptest::prelude::*;

/// Brute-force kNN: all points sorted by (squared distance, index).
fn brute_knn<const D: usize, M: Metric<D>>(
    m: M,
    pts: &[[f64; D]],
    x: &[f64; D],
    k: usize,
) -> Vec<(f64, i64)> {
    let mut all: Vec<(f64, i64)> =
        pts.iter().enumerate().map(|(j, p)| (m.dist2(x, p), j as i64)).collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    all.truncate(k);
    all.into_iter().map(|(d2, j)| (d2.sqrt(), j)).collect()
}

fn check_knn<const D: usize>(
    pts: &[[f64; D]],
    boxsize: Option<[f64; D]>,
    k: usize,
    leafsize: usize,
) {
    let tree = KdTree::new(pts, boxsize, leafsize).unwrap();
    let n = pts.len();
    let (mut d, mut i) = (vec![0.0; n * k], vec![0i64; n * k]);
    tree.knn(Queries::Own, k, &mut d, &mut i).unwrap();
    for q in 0..n {
        let want = match boxsize {
            Some(b) => brute_knn(Periodic::new(b).unwrap(), pts, &pts[q], k),
            None => brute_knn(Open, pts, &pts[q], k),
        };
        let got: Vec<(f64, i64)> = (0..k).map(|c| (d[q * k + c], i[q * k + c])).collect();
        assert_eq!(got, want, "query {q}");
    }
}

/// Brute-force ball: indices of all points within `r` of `x`, ascending.
fn brute_ball<const D: usize>(
    boxsize: Option<[f64; D]>,
    pts: &[[f64; D]],
    x: &[f64; D],
    r: f64,
) -> Vec<i64> {
    (0..pts.len()).filter(|&j| dist2_in(boxsize, x, &pts[j]) <= r * r).map(|j| j as i64).collect()
}

/// Squared distance, open or periodic.
fn dist2_in<const D: usize>(boxsize: Option<[f64; D]>, x: &[f64; D], y: &[f64; D]) -> f64 {
    match boxsize {
        Some(b) => Periodic::new(b).unwrap().dist2(x, y),
        None => Open.dist2(x, y),
    }
}

fn check_ball<const D: usize>(pts: &[[f64; D]], boxsize: Option<[f64; D]>, r: f64) {
    let tree = KdTree::new(pts, boxsize, 4).unwrap();
    let nb = tree.query_radius(Queries::Own, &[r], true).unwrap();
    for q in 0..pts.len() {
        let want: Vec<i64> = (0..pts.len())
            .filter(|&j| {
                let d2 = match boxsize {
                    Some(b) => Periodic::new(b).unwrap().dist2(&pts[q], &pts[j]),
                    None => Open.dist2(&pts[q], &pts[j]),
                };
                d2 <= r * r
            })
            .map(|j| j as i64)
            .collect();
        let (s, e) = (nb.offsets[q] as usize, nb.offsets[q + 1] as usize);
        assert_eq!(nb.indices[s..e], want[..], "query {q}");
    }
}

fn points<const D: usize>(max: usize) -> impl Strategy<Value = Vec<[f64; D]>> {
    let coord = prop_oneof![
        4 => 0.0..1.0f64,
        1 => (0..4u32).prop_map(|v| v as f64 * 0.25), // lattice values: ties and duplicates
        1 => 0.45..0.46f64,                            // a tight cluster
    ];
    prop::collection::vec(prop::array::uniform::<_, D>(coord), 1..max)
        .prop_map(|v| v.into_iter().map(|a| a.map(|c: f64| c.min(0.999_999))).collect())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn knn_matches_brute_force_3d(pts in points::<3>(120), k in 1usize..40, leaf in 1usize..20, periodic in any::<bool>()) {
        let k = k.min(pts.len());
        check_knn(&pts, periodic.then_some([1.0; 3]), k, leaf);
    }

    #[test]
    fn knn_matches_brute_force_2d(pts in points::<2>(120), k in 1usize..40, periodic in any::<bool>()) {
        let k = k.min(pts.len());
        check_knn(&pts, periodic.then_some([1.0, 1.0]), k, 6);
    }

    #[test]
    fn knn_matches_brute_force_1d(pts in points::<1>(80), k in 1usize..20, periodic in any::<bool>()) {
        let k = k.min(pts.len());
        check_knn(&pts, periodic.then_some([1.0]), k, 3);
    }

    #[test]
    fn ball_matches_brute_force(pts in points::<3>(150), r in 0.0..0.6f64, periodic in any::<bool>()) {
        check_ball(&pts, periodic.then_some([1.0; 3]), r);
    }
}

#[test]
fn k_equal_to_n_and_single_point() {
    let pts: Vec<[f64; 3]> =
        (0..50).map(|i| [(i as f64 * 0.37) % 1.0, (i as f64 * 0.61) % 1.0, 0.5]).collect();
    check_knn(&pts, None, 50, 8);
    check_knn(&pts, Some([1.0; 3]), 50, 8);
    check_knn(&[[0.3, 0.2]], None, 1, 12);
}

#[test]
fn periodic_points_near_faces_see_each_other() {
    let pts = [[0.01, 0.5, 0.5], [0.99, 0.5, 0.5], [0.5, 0.5, 0.5]];
    let tree = KdTree::new(&pts, Some([1.0; 3]), 1).unwrap();
    let (mut d, mut i) = (vec![0.0; 6], vec![0; 6]);
    tree.knn(Queries::Own, 2, &mut d, &mut i).unwrap();
    assert_eq!(i[1], 1);
    assert!((d[1] - 0.02).abs() < 1e-12);
}

#[test]
fn arbitrary_queries_equal_own_queries() {
    let pts: Vec<[f64; 3]> = (0..500)
        .map(|i| {
            let t = i as f64;
            [(t * 0.618_034) % 1.0, (t * 0.414_214) % 1.0, (t * 0.732_051) % 1.0]
        })
        .collect();
    let tree = KdTree::new(&pts, None, 12).unwrap();
    let k = 10;
    let (mut d1, mut i1) = (vec![0.0; 500 * k], vec![0; 500 * k]);
    let (mut d2, mut i2) = (vec![0.0; 500 * k], vec![0; 500 * k]);
    tree.knn(Queries::Own, k, &mut d1, &mut i1).unwrap();
    tree.knn(Queries::Points(&pts), k, &mut d2, &mut i2).unwrap();
    assert_eq!((d1, i1), (d2, i2));
}

#[test]
fn bad_input_is_refused() {
    let pts = [[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]];
    assert!(KdTree::<3>::new(&[], None, 8).is_err());
    assert!(KdTree::new(&[[f64::NAN, 0.0, 0.0]], None, 8)
        .unwrap_err()
        .to_string()
        .contains("finite"));
    assert!(KdTree::new(&pts, Some([0.4, 1.0, 1.0]), 8)
        .unwrap_err()
        .to_string()
        .contains("outside"));
    assert!(KdTree::new(&pts, Some([-1.0, 1.0, 1.0]), 8)
        .unwrap_err()
        .to_string()
        .contains("boxsize"));
    let tree = KdTree::new(&pts, None, 8).unwrap();
    let (mut d, mut i) = (vec![0.0; 6], vec![0; 6]);
    assert!(tree.knn(Queries::Own, 3, &mut d, &mut i).unwrap_err().to_string().contains("k"));
    assert!(tree.knn(Queries::Own, 0, &mut d, &mut i).is_err());
    assert!(tree.query_radius(Queries::Own, &[-1.0], false).is_err());
}

#[test]
fn thread_count_does_not_change_results() {
    let pts: Vec<[f64; 3]> = (0..20_000)
        .map(|i| {
            let t = i as f64;
            [(t * 0.618_034) % 1.0, (t * 0.414_214) % 1.0, (t * 0.732_051) % 1.0]
        })
        .collect();
    let run = |threads| {
        crate::parallel::with_workers(Some(threads), || {
            let tree = KdTree::new(&pts, Some([1.0; 3]), 12).unwrap();
            let (mut d, mut i) = (vec![0.0; 20_000 * 8], vec![0; 20_000 * 8]);
            tree.knn(Queries::Own, 8, &mut d, &mut i).unwrap();
            (tree.perm.clone(), d, i, tree.query_radius(Queries::Own, &[0.03], true).unwrap())
        })
        .unwrap()
    };
    assert_eq!(run(1), run(4));
}

/// `n` points uniform in `[lo, lo + side)^3` from a xorshift generator.
fn cube(n: usize, lo: f64, side: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut s = seed;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        lo + side * ((s >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

#[test]
fn grouped_search_is_exact_where_the_density_estimate_fails() {
    // a dense clump inside a sparse cloud: leaves of the cloud whose ancestors hold the clump
    // estimate far too small a k-th distance, so the search must fall back to a tree search
    let mut pts = cube(300, 0.5, 1e-3, 7);
    pts.extend(cube(80, 0.0, 1.0, 11));
    let (k, leafsize) = (32, 4);
    let tree = KdTree::new(&pts, None, leafsize).unwrap();
    let underestimated = (tree.first_leaf..tree.nodes.len()).any(|leaf| {
        let nd = tree.nodes[leaf];
        let reach = tree.reach_estimate(leaf, k).unwrap_or(f64::INFINITY);
        (nd.start..nd.end).any(|i| {
            let x = tree.points[i as usize];
            brute_knn(Open, &tree.points, &x, k)[k - 1].0 > reach
        })
    });
    assert!(underestimated, "the case should defeat the estimate somewhere");
    check_knn(&pts, None, k, leafsize);
    check_knn(&pts, Some([1.0; 3]), k, leafsize);
}

#[test]
fn grouped_search_is_exact_for_points_without_volume() {
    // all on one plane: no box has a volume to estimate a density from
    let pts: Vec<[f64; 3]> =
        cube(400, 0.0, 1.0, 5).into_iter().map(|p| [p[0], p[1], 0.5]).collect();
    let tree = KdTree::new(&pts, None, 8).unwrap();
    assert!(tree.reach_estimate(tree.first_leaf, 16).is_none());
    check_knn(&pts, None, 16, 8);
    // and all in one place
    check_knn(&vec![[0.25, 0.5, 0.75]; 40], None, 7, 4);
}

#[test]
fn unsorted_rows_hold_the_same_neighbours_with_the_kth_last() {
    let pts = cube(3000, 0.0, 1.0, 3);
    let tree = KdTree::new(&pts, Some([1.0; 3]), 16).unwrap();
    let k = 32;
    let rows = |sorted: bool| {
        let out = std::sync::Mutex::new(vec![Vec::new(); pts.len()]);
        let f = |i: usize, row: &[(f64, u32)]| out.lock().unwrap()[i] = row.to_vec();
        if sorted {
            tree.knn_each_own(k, f);
        } else {
            tree.knn_each_own_unsorted(k, f);
        }
        out.into_inner().unwrap()
    };
    let (sorted, unsorted) = (rows(true), rows(false));
    for (s, mut u) in sorted.into_iter().zip(unsorted) {
        assert_eq!(u.len(), k);
        assert_eq!(u[k - 1].0, s[k - 1].0);
        u.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut s = s;
        s.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert_eq!(u, s);
    }
}

#[test]
fn arbitrary_queries_match_brute_force_near_and_far() {
    // queries inside the cloud, on its points, far outside it, and many in one leaf
    let pts = cube(2000, 0.0, 1.0, 13);
    let mut queries = cube(500, -0.2, 1.4, 17);
    queries.extend_from_slice(&pts[..50]);
    queries.extend(cube(40, 5.0, 10.0, 19));
    queries.extend(cube(300, 0.3, 1e-3, 23));
    for boxsize in [None, Some([1.0; 3])] {
        let tree = KdTree::new(&pts, boxsize, 16).unwrap();
        let queries: Vec<[f64; 3]> = match boxsize {
            Some(_) => tree.prepare_queries(&queries).unwrap(),
            None => queries.clone(),
        };
        let k = 24;
        let m = queries.len();
        let (mut d, mut i) = (vec![0.0; m * k], vec![0i64; m * k]);
        tree.knn(Queries::Points(&queries), k, &mut d, &mut i).unwrap();
        for (q, x) in queries.iter().enumerate() {
            let want = match boxsize {
                Some(b) => brute_knn(Periodic::new(b).unwrap(), &pts, x, k),
                None => brute_knn(Open, &pts, x, k),
            };
            let got: Vec<(f64, i64)> = (0..k).map(|c| (d[q * k + c], i[q * k + c])).collect();
            assert_eq!(got, want, "query {q} at {x:?}");
        }
    }
}

#[test]
fn ball_with_one_radius_per_point_matches_brute_force() {
    let mut pts = cube(1500, 0.0, 1.0, 29);
    pts.extend(cube(200, 0.4, 1e-3, 31));
    for boxsize in [None, Some([1.0; 3])] {
        let tree = KdTree::new(&pts, boxsize, 16).unwrap();
        let radius: Vec<f64> =
            (0..pts.len()).map(|j| 0.02 + 0.1 * ((j as f64 * 0.37) % 1.0)).collect();
        for queries in [Queries::Own, Queries::Points(&pts)] {
            let nb = tree.query_radius(queries, &radius, true).unwrap();
            for q in 0..pts.len() {
                let want = brute_ball(boxsize, &pts, &pts[q], radius[q]);
                let (s, e) = (nb.offsets[q] as usize, nb.offsets[q + 1] as usize);
                assert_eq!(nb.indices[s..e], want[..], "query {q}");
                let dist = nb.distances.as_ref().unwrap();
                for (c, &j) in want.iter().enumerate() {
                    assert_eq!(dist[s + c], dist2_in(boxsize, &pts[q], &pts[j as usize]).sqrt());
                }
            }
        }
    }
}

#[test]
fn ball_of_arbitrary_queries_matches_brute_force() {
    let pts = cube(1500, 0.0, 1.0, 37);
    let mut queries = cube(400, -0.2, 1.4, 41);
    queries.extend(cube(30, 5.0, 10.0, 43)); // far away: empty rows
    queries.extend(cube(200, 0.6, 1e-3, 47)); // crowded in one leaf
    for boxsize in [None, Some([1.0; 3])] {
        let tree = KdTree::new(&pts, boxsize, 16).unwrap();
        let queries: Vec<[f64; 3]> = match boxsize {
            Some(_) => tree.prepare_queries(&queries).unwrap(),
            None => queries.clone(),
        };
        let radius: Vec<f64> =
            (0..queries.len()).map(|q| 0.01 + 0.12 * ((q as f64 * 0.61) % 1.0)).collect();
        let nb = tree.query_radius(Queries::Points(&queries), &radius, false).unwrap();
        assert!(nb.distances.is_none());
        for (q, x) in queries.iter().enumerate() {
            let want = brute_ball(boxsize, &pts, x, radius[q]);
            let (s, e) = (nb.offsets[q] as usize, nb.offsets[q + 1] as usize);
            assert_eq!(nb.indices[s..e], want[..], "query {q}");
        }
    }
}

/// A refitted tree over moved points answers exactly like a tree built on them.
fn check_refit<const D: usize>(pts: &[[f64; D]], boxsize: Option<[f64; D]>, shift: f64, seed: u64) {
    let mut tree = KdTree::new(pts, boxsize, 8).unwrap();
    // move every point by up to `shift` per axis (a drift), wrapping into the box
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut moved_tree: Vec<[f64; D]> = tree.points().to_vec();
    for p in moved_tree.iter_mut() {
        for a in 0..D {
            p[a] += shift * (2.0 * next() - 1.0);
        }
        if let Some(b) = boxsize {
            Periodic::new(b).unwrap().wrap(p);
        }
    }
    let mut moved = vec![[0.0; D]; pts.len()];
    for (t, &c) in tree.permutation().iter().enumerate() {
        moved[c as usize] = moved_tree[t];
    }
    let before = tree.leaf_volume();
    tree.refit(&moved_tree).unwrap();
    assert!(tree.leaf_volume() >= 0.0 && before > 0.0);
    let fresh = KdTree::new(&moved, boxsize, 8).unwrap();
    let (n, k) = (pts.len(), 10);
    let (mut d1, mut i1) = (vec![0.0; n * k], vec![0i64; n * k]);
    let (mut d2, mut i2) = (vec![0.0; n * k], vec![0i64; n * k]);
    tree.knn(Queries::Points(&moved), k, &mut d1, &mut i1).unwrap();
    fresh.knn(Queries::Points(&moved), k, &mut d2, &mut i2).unwrap();
    assert_eq!(i1, i2);
    assert_eq!(d1, d2);
    assert!(tree.refit(&moved_tree[1..]).is_err());
}

#[test]
fn refit_after_a_drift_is_exact() {
    let pts: Vec<[f64; 3]> = (0..2000)
        .map(|i| {
            let f = i as f64;
            [(f * 0.618034).fract(), (f * 0.414214).fract(), (f * 0.732051).fract()]
        })
        .collect();
    check_refit(&pts, None, 0.05, 1);
    check_refit(&pts, Some([1.0; 3]), 0.05, 2);
    check_refit(&pts, Some([1.0; 3]), 0.4, 3); // far: boxes overlap, answers still exact
    let line: Vec<[f64; 1]> = (0..500).map(|i| [(i as f64 * 0.618034).fract()]).collect();
    check_refit(&line, Some([1.0]), 0.1, 4);
}
