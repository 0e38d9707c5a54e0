//! BVH parse throughput (MB/s) on CMU 02_05 (read from the shared assets, not the repository).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use skeleton::bvh::{BvhOptions, parse_bvh};
use skeleton::data::test_assets_dir;
use std::hint::black_box;

fn bvh_parse(c: &mut Criterion) {
    let path = test_assets_dir().join("mocap/cmu/02_05.bvh");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("skipping bvh_parse: {} not found", path.display());
        return;
    };
    let mut group = c.benchmark_group("bvh_parse");
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.sample_size(20);
    group.bench_function("02_05", |b| {
        b.iter(|| {
            let import = parse_bvh(black_box(&text), "02_05.bvh", &BvhOptions::default());
            black_box(import.map(|i| i.motion.frame_count()).unwrap_or(0))
        })
    });
    group.finish();
}

criterion_group!(benches, bvh_parse);
criterion_main!(benches);
