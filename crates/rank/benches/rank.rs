//! Benchmarks for issue 8: action replacement DP vs brute force, re-ranking 1000 scenes, and
//! the event-clip affinity matrix on the shared CMU data.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rank::divrank::{DivRankOptions, OrganicWalk, divrank};
use rank::gather::Isa;
use rank::graph::{DenseGraph, top_k};
use rank::pagerank::{PageRankOptions, pagerank};
use rank::plausibility::{PlausibilityWeights, SceneMeasures, plausibility, prior_from_penalties};
use rank::replace::{CycleCosts, brute_force, dynamic_program};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Duration;

fn random_costs(p: usize, n: usize, seed: u64) -> CycleCosts {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tables = (0..p)
        .map(|_| (0..n * n).map(|_| rng.random::<f64>()).collect())
        .collect();
    CycleCosts::new(vec![n; p], tables).unwrap()
}

fn replace(c: &mut Criterion) {
    let mut g = c.benchmark_group("replace");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    // p = 3 at N = 300: both measured (2.7e7 brute-force choices). p = 4 (a two-character
    // event): brute force at N = 300 has 8.1e9 choices (minutes per run), so both are measured
    // at N = 40…100 and the DP at 300; the ratio at 300 is extrapolated from the fitted powers.
    for &(p, n, brute) in &[
        (3usize, 300usize, true),
        (4, 40, true),
        (4, 60, true),
        (4, 80, true),
        (4, 100, true),
        (4, 300, false),
    ] {
        let costs = random_costs(p, n, 1);
        g.bench_with_input(BenchmarkId::new(format!("dp_p{p}"), n), &costs, |b, c| {
            b.iter(|| black_box(dynamic_program(c)))
        });
        if brute {
            g.bench_with_input(
                BenchmarkId::new(format!("brute_p{p}"), n),
                &costs,
                |b, c| b.iter(|| black_box(brute_force(c))),
            );
        }
    }
    g.finish();
}

/// 1000 scenes in 10 clusters on a plane: similarity 1/(d + ε), measures per scene.
fn scenes(n: usize) -> (DenseGraph, Vec<SceneMeasures>) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let centres: Vec<[f64; 2]> = (0..10)
        .map(|_| [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0])
        .collect();
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let c = centres[i % 10];
            [
                c[0] + rng.random::<f64>() - 0.5,
                c[1] + rng.random::<f64>() - 0.5,
            ]
        })
        .collect();
    let d: Vec<f64> = (0..n * n)
        .map(|k| {
            let (a, b) = (pts[k / n], pts[k % n]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .collect();
    let s = rank::similarity::similarity_matrix(&d, n, 0.01);
    let g = DenseGraph::from_similarity(n, &s, "bench").unwrap();
    let m = (0..n)
        .map(|_| SceneMeasures {
            deform_spatial: rng.random(),
            deform_temporal: rng.random(),
            residual_spatial: rng.random(),
            residual_temporal: rng.random(),
            collision: rng.random::<f64>() * 0.1,
            clips: (0..8).map(|_| rng.random_range(0..40)).collect(),
        })
        .collect();
    (g, m)
}

fn rerank(c: &mut Criterion) {
    let n = 1000;
    let (g, m) = scenes(n);
    let w = PlausibilityWeights {
        collision: 5.0,
        ..Default::default()
    };
    let prefs = BTreeMap::new();
    let prior = |w: &PlausibilityWeights| {
        let p: Vec<f64> = m.iter().map(|x| plausibility(x, w, &prefs).total).collect();
        prior_from_penalties(&p)
    };
    let mut group = c.benchmark_group("rerank_1000");
    group.sample_size(10);
    group.bench_function("quality", |b| {
        b.iter(|| {
            let p = prior(&w);
            black_box(top_k(&p, 10))
        })
    });
    group.bench_function("visualrank", |b| {
        b.iter(|| {
            let p = prior(&w);
            let opts = PageRankOptions {
                tol: 1e-9,
                ..Default::default()
            };
            black_box(top_k(&pagerank(&g, Some(&p), &opts).unwrap(), 10))
        })
    });
    let knn = g.nearest_neighbours(30);
    for isa in Isa::available() {
        let walk = OrganicWalk::new(&knn, 0.25).unwrap().with_isa(isa);
        group.bench_function(format!("divrank_knn30_{}", isa.name()), |b| {
            b.iter(|| {
                let p = prior(&w);
                let opts = DivRankOptions {
                    tol: 1e-9,
                    ..Default::default()
                };
                black_box(top_k(&walk.divrank(Some(&p), &opts).unwrap().0, 10))
            })
        });
    }
    group.bench_function("divrank", |b| {
        b.iter(|| {
            let p = prior(&w);
            let opts = DivRankOptions {
                tol: 1e-9,
                ..Default::default()
            };
            black_box(top_k(&divrank(&g, Some(&p), &opts).unwrap(), 10))
        })
    });
    group.finish();
}

fn affinity(c: &mut Criterion) {
    let data = skeleton::data::test_assets_dir();
    let labels = skeleton::data::workspace_root().join("assets/labels/cmu_fight.json");
    let Ok(db) = motion_graph::MotionDb::build(&data, &Default::default()) else {
        eprintln!(
            "affinity bench skipped: no motion data under {}",
            data.display()
        );
        return;
    };
    let segments = motion_graph::labels::load_labels(&labels, &db).unwrap();
    let events = rank::affinity::event_clips(&segments);
    let feats = rank::affinity::database_features(&db).unwrap();
    let seqs: Vec<&[u64]> = events
        .iter()
        .map(|e| &feats[e.clip][e.first..=e.last])
        .collect();
    eprintln!(
        "affinity: {} event clips, {} database frames",
        events.len(),
        db.total_frames()
    );
    let mut group = c.benchmark_group("affinity");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("features_all_frames", |b| {
        b.iter(|| black_box(rank::affinity::database_features(&db).unwrap()))
    });
    group.bench_function("dtw_all_event_pairs", |b| {
        b.iter(|| black_box(rank::affinity::dtw_matrix(&seqs)))
    });
    group.finish();
}

criterion_group!(benches, replace, rerank, affinity);
criterion_main!(benches);
