//! Featherstone's articulated-body algorithm (O(n) forward dynamics) in body coordinates, with
//! preallocated per-body scratch so that a step does not allocate.

use crate::model::{JointKind, Model};
use crate::spatial::{Transform, ang, cross_force, cross_motion, join, lin};
use nalgebra::{Matrix3, Matrix6, Quaternion, UnitQuaternion, Vector3, Vector6};

/// Per-body kinematic and articulated-body quantities of the last evaluation.
#[derive(Debug, Clone)]
pub struct BodyScratch {
    /// child_from_parent Plücker transform.
    pub x: Transform,
    /// world_from_body rotation.
    pub world_from_body: Matrix3<f64>,
    /// Body origin in the world.
    pub position: Vector3<f64>,
    /// Spatial velocity in body coordinates.
    pub velocity: Vector6<f64>,
    /// Velocity-product acceleration term.
    pub c: Vector6<f64>,
    /// Motion subspace columns (revolute/universal/ball; unused for free/fixed).
    pub s: [Vector6<f64>; 3],
    /// Articulated inertia and bias force.
    pub ia: Matrix6<f64>,
    pub pa: Vector6<f64>,
    pub u: [Vector6<f64>; 3],
    pub dinv: Matrix3<f64>,
    pub uu: Vector3<f64>,
    /// Spatial acceleration in body coordinates.
    pub acc: Vector6<f64>,
    /// External force on the body (body coordinates, about the body origin).
    pub f_ext: Vector6<f64>,
}

impl Default for BodyScratch {
    fn default() -> Self {
        BodyScratch {
            x: Transform::identity(),
            world_from_body: Matrix3::identity(),
            position: Vector3::zeros(),
            velocity: Vector6::zeros(),
            c: Vector6::zeros(),
            s: [Vector6::zeros(); 3],
            ia: Matrix6::zeros(),
            pa: Vector6::zeros(),
            u: [Vector6::zeros(); 3],
            dinv: Matrix3::zeros(),
            uu: Vector3::zeros(),
            acc: Vector6::zeros(),
            f_ext: Vector6::zeros(),
        }
    }
}

/// Reads the unit quaternion stored as (w, x, y, z) at `q[i..i+4]`.
#[inline]
pub fn quat_at(q: &[f64], i: usize) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q[i], q[i + 1], q[i + 2], q[i + 3]))
}

/// Writes a unit quaternion as (w, x, y, z) at `q[i..i+4]`.
#[inline]
pub fn set_quat(q: &mut [f64], i: usize, r: &UnitQuaternion<f64>) {
    q[i] = r.w;
    q[i + 1] = r.i;
    q[i + 2] = r.j;
    q[i + 3] = r.k;
}

/// parent_from_child rotation of a joint (free: world_from_body).
#[inline]
pub fn joint_rotation(kind: &JointKind, q: &[f64], qi: usize) -> Matrix3<f64> {
    match kind {
        JointKind::Free => *quat_at(q, qi + 3).to_rotation_matrix().matrix(),
        JointKind::Ball => *quat_at(q, qi).to_rotation_matrix().matrix(),
        JointKind::Fixed => Matrix3::identity(),
        JointKind::Revolute { axis } => rot_axis(axis, q[qi]),
        JointKind::Universal { axes } => rot_axis(&axes[0], q[qi]) * rot_axis(&axes[1], q[qi + 1]),
    }
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
#[inline]
pub fn rot_axis(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = crate::spatial::skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// Pass 1 of the ABA: transforms, world poses, velocities and velocity-product terms.
pub fn kinematics(model: &Model, q: &[f64], v: &[f64], scratch: &mut [BodyScratch]) {
    positions(model, q, scratch);
    velocities(model, v, scratch);
}

/// The position half of pass 1: joint transforms, world poses and motion subspaces.
pub fn positions(model: &Model, q: &[f64], scratch: &mut [BodyScratch]) {
    for (i, b) in model.bodies.iter().enumerate() {
        let qi = b.q_index;
        let (parent_rot, parent_pos) = match b.parent {
            Some(p) => (scratch[p].world_from_body, scratch[p].position),
            None => (Matrix3::identity(), Vector3::zeros()),
        };
        let sc = &mut scratch[i];
        let (r_pj, offset) = match b.joint.kind {
            JointKind::Free => (
                joint_rotation(&b.joint.kind, q, qi),
                Vector3::new(q[qi], q[qi + 1], q[qi + 2]),
            ),
            JointKind::Universal { axes } => {
                let r1 = rot_axis(&axes[1], q[qi + 1]);
                let s0 = r1.transpose() * axes[0];
                sc.s[0] = join(&s0, &Vector3::zeros());
                sc.s[1] = join(&axes[1], &Vector3::zeros());
                (rot_axis(&axes[0], q[qi]) * r1, b.parent_from_joint)
            }
            JointKind::Revolute { axis } => {
                sc.s[0] = join(&axis, &Vector3::zeros());
                (rot_axis(&axis, q[qi]), b.parent_from_joint)
            }
            JointKind::Ball => {
                for k in 0..3 {
                    let mut e = Vector6::zeros();
                    e[k] = 1.0;
                    sc.s[k] = e;
                }
                (joint_rotation(&b.joint.kind, q, qi), b.parent_from_joint)
            }
            JointKind::Fixed => (Matrix3::identity(), b.parent_from_joint),
        };
        sc.x = Transform {
            e: r_pj.transpose(),
            r: offset,
        };
        sc.world_from_body = parent_rot * r_pj;
        sc.position = parent_pos + parent_rot * offset;
    }
}

/// The velocity half of pass 1 (needs [`positions`] for the same q): body velocities and
/// velocity-product accelerations.
pub fn velocities(model: &Model, v: &[f64], scratch: &mut [BodyScratch]) {
    for (i, b) in model.bodies.iter().enumerate() {
        let vi = b.v_index;
        let parent_vel = match b.parent {
            Some(p) => scratch[p].velocity,
            None => Vector6::zeros(),
        };
        let sc = &mut scratch[i];
        let (vj, cj) = match b.joint.kind {
            JointKind::Free => (
                Vector6::new(v[vi], v[vi + 1], v[vi + 2], v[vi + 3], v[vi + 4], v[vi + 5]),
                Vector6::zeros(),
            ),
            JointKind::Fixed => (Vector6::zeros(), Vector6::zeros()),
            JointKind::Revolute { .. } => (sc.s[0] * v[vi], Vector6::zeros()),
            JointKind::Universal { axes } => {
                let s0 = Vector3::new(sc.s[0][0], sc.s[0][1], sc.s[0][2]);
                let cj = -v[vi] * v[vi + 1] * axes[1].cross(&s0);
                (
                    sc.s[0] * v[vi] + sc.s[1] * v[vi + 1],
                    join(&cj, &Vector3::zeros()),
                )
            }
            JointKind::Ball => (
                Vector6::new(v[vi], v[vi + 1], v[vi + 2], 0.0, 0.0, 0.0),
                Vector6::zeros(),
            ),
        };
        let vel = sc.x.apply_motion(&parent_vel) + vj;
        sc.velocity = vel;
        sc.c = cj + cross_motion(&vel, &vj);
    }
}

/// Passes 2 and 3 of the ABA: given kinematics, joint forces `tau`, joint armature (added to
/// the joint-space inertia diagonal) and the external forces in `scratch[i].f_ext`, writes the joint accelerations into `qdd`. Returns the index of a body
/// whose articulated inertia is singular, if any.
pub fn articulated_dynamics(
    model: &Model,
    tau: &[f64],
    armature: &[f64],
    scratch: &mut [BodyScratch],
    qdd: &mut [f64],
) -> Result<(), usize> {
    let n = model.bodies.len();
    for (i, b) in model.bodies.iter().enumerate() {
        let sc = &mut scratch[i];
        sc.ia = b.spatial_inertia;
        sc.pa = cross_force(&sc.velocity, &(b.spatial_inertia * sc.velocity)) - sc.f_ext;
    }
    for i in (0..n).rev() {
        let b = &model.bodies[i];
        let vi = b.v_index;
        let k = match b.joint.kind {
            JointKind::Free | JointKind::Fixed => 0,
            other => other.nv(),
        };
        let (ia_child, pa_child);
        {
            let sc = &mut scratch[i];
            let mut d = Matrix3::identity();
            for a in 0..k {
                sc.u[a] = sc.ia * sc.s[a];
                sc.uu[a] = tau[vi + a] - sc.s[a].dot(&sc.pa);
            }
            for a in 0..k {
                for c in 0..k {
                    d[(a, c)] = sc.s[a].dot(&sc.u[c]);
                }
                d[(a, a)] += armature[vi + a];
            }
            sc.dinv = match k {
                0 => Matrix3::zeros(),
                1 => {
                    if !(d[(0, 0)] > 0.0) {
                        return Err(i);
                    }
                    let mut m = Matrix3::zeros();
                    m[(0, 0)] = 1.0 / d[(0, 0)];
                    m
                }
                2 => {
                    let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
                    if !(det > 0.0) {
                        return Err(i);
                    }
                    Matrix3::new(
                        d[(1, 1)] / det,
                        -d[(0, 1)] / det,
                        0.0,
                        -d[(1, 0)] / det,
                        d[(0, 0)] / det,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                    )
                }
                _ => d.try_inverse().ok_or(i)?,
            };
            if b.parent.is_none() {
                continue;
            }
            let mut ia = sc.ia;
            let mut pa = sc.pa;
            for a in 0..k {
                let mut du = 0.0;
                for c in 0..k {
                    let w = sc.dinv[(a, c)];
                    du += w * sc.uu[c];
                    ia -= sc.u[a] * (sc.u[c].transpose() * w);
                }
                pa += sc.u[a] * du;
            }
            pa += ia * sc.c;
            ia_child = sc.x.inertia_to_parent(&ia);
            pa_child = sc.x.apply_force_transpose(&pa);
        }
        if let Some(p) = b.parent {
            scratch[p].ia += ia_child;
            scratch[p].pa += pa_child;
        }
    }
    for (i, b) in model.bodies.iter().enumerate() {
        let vi = b.v_index;
        let parent_acc = match b.parent {
            Some(p) => scratch[p].acc,
            None => Vector6::zeros(),
        };
        let sc = &mut scratch[i];
        match b.joint.kind {
            JointKind::Free => {
                let rhs = Vector6::new(
                    tau[vi],
                    tau[vi + 1],
                    tau[vi + 2],
                    tau[vi + 3],
                    tau[vi + 4],
                    tau[vi + 5],
                ) - sc.pa;
                let chol = sc.ia.cholesky().ok_or(i)?;
                let a = chol.solve(&rhs);
                qdd[vi..vi + 6].copy_from_slice(a.as_slice());
                sc.acc = a;
            }
            JointKind::Fixed => {
                sc.acc = sc.x.apply_motion(&parent_acc) + sc.c;
            }
            kind => {
                let k = kind.nv();
                let a = sc.x.apply_motion(&parent_acc) + sc.c;
                let mut rhs = Vector3::zeros();
                for c in 0..k {
                    rhs[c] = sc.uu[c] - sc.u[c].dot(&a);
                }
                let mut acc = a;
                for r in 0..k {
                    let mut x = 0.0;
                    for c in 0..k {
                        x += sc.dinv[(r, c)] * rhs[c];
                    }
                    qdd[vi + r] = x;
                    acc += sc.s[r] * x;
                }
                sc.acc = acc;
            }
        }
    }
    Ok(())
}

/// Kinetic energy ½ Σ vᵢᵀ Iᵢ vᵢ from the velocities of the last `kinematics` call.
pub fn kinetic_energy(model: &Model, scratch: &[BodyScratch]) -> f64 {
    model
        .bodies
        .iter()
        .zip(scratch)
        .map(|(b, s)| 0.5 * s.velocity.dot(&(b.spatial_inertia * s.velocity)))
        .sum()
}

/// Total spatial momentum in world coordinates about the world origin: (angular; linear).
pub fn momentum(model: &Model, scratch: &[BodyScratch]) -> Vector6<f64> {
    let mut total = Vector6::zeros();
    for (b, s) in model.bodies.iter().zip(scratch) {
        let h = b.spatial_inertia * s.velocity;
        let (hn, hf) = (s.world_from_body * ang(&h), s.world_from_body * lin(&h));
        total += join(&(hn + s.position.cross(&hf)), &hf);
    }
    total
}

/// World position of a body's centre of mass.
pub fn com_world(model: &Model, scratch: &[BodyScratch], i: usize) -> Vector3<f64> {
    scratch[i].position + scratch[i].world_from_body * model.bodies[i].com
}
