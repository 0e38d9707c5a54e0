//! Forward kinematics per frame for the CMU 31-joint skeleton, with the reusable buffer.

#[path = "../tests/support/cmu.rs"]
mod cmu;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DQuat, DVec3};
use skeleton::{ForwardKinematics, Pose, RigidTransform, forward_kinematics};
use std::hint::black_box;

fn poses(joints: usize, count: usize) -> Vec<Pose> {
    (0..count)
        .map(|f| {
            let t = f as f64 * 0.01;
            let mut pose = Pose::identity(joints);
            for (j, q) in pose.rotations.iter_mut().enumerate() {
                let a = t + j as f64 * 0.37;
                *q = DQuat::from_euler(
                    glam::EulerRot::ZYX,
                    a.sin() * 0.5,
                    a.cos() * 0.4,
                    (2.0 * a).sin() * 0.3,
                );
            }
            pose.root_translation = DVec3::new(t.sin(), 0.0, t.cos());
            pose
        })
        .collect()
}

fn bench_fk(c: &mut Criterion) {
    let skel = cmu::cmu_skeleton();
    let frames = poses(skel.len(), 256);
    let mut group = c.benchmark_group("fk_cmu31");
    let mut fk = ForwardKinematics::default();
    let mut i = 0;
    group.bench_function("reusable_buffer", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            fk.compute(&skel, black_box(&frames[i]), RigidTransform::IDENTITY);
            black_box(fk.world_from_joint.last().copied())
        })
    });
    let mut k = 0;
    group.bench_function("allocating", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            black_box(forward_kinematics(&skel, black_box(&frames[k])))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_fk);
criterion_main!(benches);
