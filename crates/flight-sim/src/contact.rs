//! Penalty contact with the ground plane y = height and with static spheres (obstacles):
//! a spring-damper normal force on each contact point and regularized Coulomb friction
//! (viscous below slip μ·F_n/damping, with the normal damper's coefficient, Coulomb above).

use crate::aba::BodyScratch;
use crate::model::{Body, Shape};
use crate::spatial::join;
use nalgebra::{Vector3, Vector6};

/// Ground plane y = `height` with penalty parameters. The penalty is explicit: keep
/// damping·dt/m and √(stiffness/m)·dt well below 1 for the lightest body m that touches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    pub height: f64,
    /// Normal stiffness (N/m per contact point).
    pub stiffness: f64,
    /// Normal damping (N·s/m per contact point).
    pub damping: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Ground {
            height: 0.0,
            stiffness: 2.0e4,
            damping: 1.5e2,
            friction: 0.8,
        }
    }
}

/// A static sphere (obstacle or target) in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: Vector3<f64>,
    pub radius: f64,
}

/// A contact point of a body: a sphere of `radius` at `point` (body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    pub point: Vector3<f64>,
    pub radius: f64,
}

/// Contact points of a body: box corners, or the two cap centres of a capsule.
pub fn contact_points(b: &Body) -> Vec<ContactPoint> {
    match b.shape {
        None => Vec::new(),
        Some(Shape::Box { size }) => {
            let h = size / 2.0;
            let mut out = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        out.push(ContactPoint {
                            point: b.com + Vector3::new(sx * h.x, sy * h.y, sz * h.z),
                            radius: 0.0,
                        });
                    }
                }
            }
            out
        }
        Some(Shape::Capsule {
            radius,
            length,
            axis,
        }) => {
            let mut d = Vector3::zeros();
            d[axis] = length / 2.0;
            vec![
                ContactPoint {
                    point: b.com + d,
                    radius,
                },
                ContactPoint {
                    point: b.com - d,
                    radius,
                },
            ]
        }
    }
}

/// Penalty force of a body's contact points (body coordinates, about the body origin).
pub fn contact_force(
    points: &[ContactPoint],
    sc: &BodyScratch,
    ground: Option<&Ground>,
    obstacles: &[Sphere],
) -> Vector6<f64> {
    let mut total = Vector6::zeros();
    let params = ground.copied().unwrap_or_default();
    let w = Vector3::new(sc.velocity[0], sc.velocity[1], sc.velocity[2]);
    let v0 = Vector3::new(sc.velocity[3], sc.velocity[4], sc.velocity[5]);
    for cp in points {
        let world_p = sc.position + sc.world_from_body * cp.point;
        let world_v = sc.world_from_body * (v0 + w.cross(&cp.point));
        let mut f_world = Vector3::zeros();
        if let Some(g) = ground {
            let depth = g.height + cp.radius - world_p.y;
            if depth > 0.0 {
                f_world += penalty(depth, &Vector3::y(), &world_v, g);
            }
        }
        for s in obstacles {
            let d = world_p - s.center;
            let dist = d.norm();
            let depth = s.radius + cp.radius - dist;
            if depth > 0.0 && dist > 1e-12 {
                f_world += penalty(depth, &(d / dist), &world_v, &params);
            }
        }
        if f_world != Vector3::zeros() {
            let f = sc.world_from_body.transpose() * f_world;
            total += join(&cp.point.cross(&f), &f);
        }
    }
    total
}

/// Deepest penetration of a body's contact points into any obstacle (0 when none touches): the
/// depth the penalty force of [`contact_force`] acts on.
pub fn obstacle_depth(points: &[ContactPoint], sc: &BodyScratch, obstacles: &[Sphere]) -> f64 {
    let mut deepest: f64 = 0.0;
    for cp in points {
        let world_p = sc.position + sc.world_from_body * cp.point;
        for s in obstacles {
            deepest = deepest.max(s.radius + cp.radius - (world_p - s.center).norm());
        }
    }
    deepest
}

/// Normal spring-damper plus friction −v_t·min(μ·F_n/|v_t|, damping): Coulomb at speed,
/// viscous near sticking. The viscous slope is capped at the normal damping coefficient
/// because the penalty is explicit: an uncapped μ·F_n/ε slope (ε → 0) is far stiffer than
/// damping·dt/m < 1 allows on a light body pressed into the ground, and blew up the
/// stand-up humanoid's forearms under random actions.
fn penalty(depth: f64, n: &Vector3<f64>, v: &Vector3<f64>, g: &Ground) -> Vector3<f64> {
    let vn = v.dot(n);
    let fn_ = (g.stiffness * depth - g.damping * vn).max(0.0);
    let vt = v - n * vn;
    let vt_norm = (vt.norm_squared() + 1e-4).sqrt();
    n * fn_ - vt * (g.friction * fn_ / vt_norm).min(g.damping)
}
