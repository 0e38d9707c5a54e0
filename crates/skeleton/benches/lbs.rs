//! Linear blend skinning of the 13,380-vertex body: vertices per second, 1 thread (serial
//! path) and rayon with 1 and 2 threads (local thread pools).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{DQuat, Vec3};
use skeleton::data::workspace_root;
use skeleton::forward_kinematics;
use skeleton::mesh::load_gltf;
use skeleton::skinning::{skin_into, skin_into_serial};
use std::hint::black_box;

fn lbs(c: &mut Criterion) {
    let mesh = load_gltf(&workspace_root().join("assets/body/makehuman_cmu_mb.glb")).unwrap();
    let mut pose = mesh.rest_pose.clone();
    for (j, q) in pose.rotations.iter_mut().enumerate() {
        *q *= DQuat::from_rotation_z(0.05 * j as f64);
    }
    let world = forward_kinematics(&mesh.skeleton, &pose);
    let mut out = vec![Vec3::ZERO; mesh.positions.len()];
    let mut group = c.benchmark_group("lbs_body");
    group.throughput(Throughput::Elements(mesh.positions.len() as u64));
    group.bench_function("serial", |b| {
        b.iter(|| skin_into_serial(&mesh, black_box(&world), &mut out))
    });
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(format!("rayon_{threads}_threads"), |b| {
            pool.install(|| b.iter(|| skin_into(&mesh, black_box(&world), &mut out)))
        });
    }
    group.finish();
}

criterion_group!(benches, lbs);
criterion_main!(benches);
