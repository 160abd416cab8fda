//! Criterion benchmarks of the kd-tree: build, kNN (k = 32, every point) and radius queries,
//! with the `kiddo` crate (v6, `ImmutableKdTree`) as the Rust yardstick on the same points.
//!
//! N = 1e5 uniform points in the unit cube (3D, seeded xorshift); the build also at 1e6. Throughput is in particles
//! per second (criterion's `elem/s`). Both libraries use the global rayon pool (all cores, or
//! `RAYON_NUM_THREADS`); kiddo's batch queries are parallel by default.
//!
//! What each side does, so the numbers can be read fairly:
//! - build: sphkit copies and permutes the points into a balanced tree; kiddo builds its
//!   immutable tree with parallel construction; `sphkit_refit` moves the points of a built tree
//!   (new boxes and columns, no sort), what individual time steps do between rebuilds.
//! - kNN: sphkit writes sorted distances (not squared) and caller's indices into preallocated
//!   `n * k` arrays, ties by index; `own` queries the tree's points in tree order (its fast path,
//!   what `KDTree.query()` does), `points` queries them in the caller's order. kiddo returns a
//!   fresh `Vec` of k results (squared distances, sorted) per query, in the caller's order.
//! - radius: r gives 32 neighbours on average; sphkit builds CSR rows sorted by index; kiddo
//!   returns an unsorted `Vec` per query (its fastest form).
//!
//! Run: `cargo bench -p sphkit-core --bench tree -- --measurement-time 3 --warm-up-time 1`

use std::hint::black_box;
use std::num::NonZeroUsize;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use sphkit_core::tree::DEFAULT_LEAFSIZE;
use sphkit_core::{KdTree, Queries};

const N: usize = 100_000;
const K: usize = 32;

/// `n` points uniform in the unit cube from a xorshift64 generator (no rand dependency).
fn uniform_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut s = seed.max(1);
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

/// The radius that holds `k` neighbours on average around a point of `n` uniform in a unit cube.
fn radius_for(k: usize, n: usize) -> f64 {
    (3.0 * k as f64 / (4.0 * std::f64::consts::PI * n as f64)).cbrt()
}

type Kiddo = ImmutableKdTree<f64, 3>;

fn kiddo_tree(points: &[[f64; 3]]) -> Kiddo {
    Kiddo::new_from_slice_parallel(points).expect("kiddo build")
}

fn sphkit_tree(points: &[[f64; 3]]) -> KdTree<3> {
    KdTree::new(points, None, DEFAULT_LEAFSIZE).expect("sphkit build")
}

fn bench_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    for n in [N, 10 * N] {
        let points = uniform_points(n, 42);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("sphkit", n), |b| {
            b.iter(|| sphkit_tree(black_box(&points)))
        });
        g.bench_function(BenchmarkId::new("kiddo", n), |b| {
            b.iter(|| kiddo_tree(black_box(&points)))
        });
        // refit: the same tree over slightly moved points (a drift), instead of a rebuild
        let mut tree = sphkit_tree(&points);
        let moved: Vec<[f64; 3]> =
            tree.points().iter().map(|p| p.map(|x| (x + 1e-4).clamp(0.0, 1.0))).collect();
        g.bench_function(BenchmarkId::new("sphkit_refit", n), |b| {
            b.iter(|| tree.refit(black_box(&moved)).unwrap())
        });
    }
    g.finish();
}

fn bench_knn(c: &mut Criterion) {
    let points = uniform_points(N, 42);
    let tree = sphkit_tree(&points);
    let kd = kiddo_tree(&points);
    let k = NonZeroUsize::new(K).unwrap();

    // the two agree on the distances before anything is timed
    let (mut dist, mut index) = (vec![0.0; N * K], vec![0i64; N * K]);
    tree.knn(Queries::Own, K, &mut dist, &mut index).unwrap();
    let theirs = kd.query_batch(&points[..1000]).nearest_n::<SquaredEuclidean<f64>>(k).execute();
    for (q, row) in theirs.iter().enumerate() {
        for (j, item) in row.iter().enumerate() {
            assert!((item.distance.sqrt() - dist[q * K + j]).abs() < 1e-12, "kNN mismatch");
        }
    }

    let mut g = c.benchmark_group("knn_k32");
    g.sample_size(10).throughput(Throughput::Elements(N as u64));
    g.bench_function(BenchmarkId::new("sphkit_own", N), |b| {
        b.iter(|| tree.knn(Queries::Own, K, &mut dist, &mut index).unwrap())
    });
    g.bench_function(BenchmarkId::new("sphkit_points", N), |b| {
        b.iter(|| tree.knn(Queries::Points(black_box(&points)), K, &mut dist, &mut index).unwrap())
    });
    g.bench_function(BenchmarkId::new("kiddo", N), |b| {
        b.iter(|| {
            kd.query_batch(black_box(&points)).nearest_n::<SquaredEuclidean<f64>>(k).execute()
        })
    });
    g.finish();
}

fn bench_radius(c: &mut Criterion) {
    let points = uniform_points(N, 42);
    let tree = sphkit_tree(&points);
    let kd = kiddo_tree(&points);
    let r = radius_for(K, N);

    // same neighbour counts before anything is timed
    let ours = tree.query_radius(Queries::Own, &[r], false).unwrap();
    let theirs =
        kd.query_batch(&points[..1000]).within::<SquaredEuclidean<f64>>(r * r).unsorted().execute();
    for (q, row) in theirs.iter().enumerate() {
        let count = (ours.offsets[q + 1] - ours.offsets[q]) as usize;
        assert_eq!(count, row.len(), "radius count mismatch at query {q}");
    }

    let mut g = c.benchmark_group("radius_32");
    g.sample_size(10).throughput(Throughput::Elements(N as u64));
    g.bench_function(BenchmarkId::new("sphkit_own", N), |b| {
        b.iter(|| tree.query_radius(Queries::Own, &[r], false).unwrap())
    });
    g.bench_function(BenchmarkId::new("sphkit_own_distances", N), |b| {
        b.iter(|| tree.query_radius(Queries::Own, &[r], true).unwrap())
    });
    g.bench_function(BenchmarkId::new("kiddo_unsorted", N), |b| {
        b.iter(|| {
            kd.query_batch(black_box(&points))
                .within::<SquaredEuclidean<f64>>(r * r)
                .unsorted()
                .execute()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_build, bench_knn, bench_radius);
criterion_main!(benches);
