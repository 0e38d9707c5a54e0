//! The physics terms of Eq. 3.6: support polygon, centre-of-mass margin and penetration depths
//! with body spheres (§3.5.1), and the viewing cone of Eq. 3.5.

use glam::DVec3;
use skeleton::spheres::{BodySpheres, Sphere, penetration_depth};

use crate::actor::{PlacedActor, PoseSpace};

/// Convex hull (counter-clockwise) of floor points, by the monotone chain.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Area of a simple polygon.
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// Signed distance from `p` to the boundary of the convex polygon (positive inside); minus the
/// distance to the nearest point when outside; `-1` m for an empty polygon.
pub fn support_margin(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    match poly.len() {
        0 => -1.0,
        1 => -((p[0] - poly[0][0]).hypot(p[1] - poly[0][1])),
        n => {
            let mut inside = n >= 3;
            let mut nearest = f64::INFINITY;
            for i in 0..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let len2 = (ex * ex + ey * ey).max(1e-18);
                let t = (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0);
                let d = (p[0] - a[0] - t * ex).hypot(p[1] - a[1] - t * ey);
                nearest = nearest.min(d);
                if ex * (p[1] - a[1]) - ey * (p[0] - a[0]) < 0.0 {
                    inside = false;
                }
            }
            if inside { nearest } else { -nearest }
        }
    }
}

/// Physics of one actor: support polygon area, COM margin, self-penetration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balance {
    pub support_area: f64,
    pub com_margin: f64,
    pub self_penetration: f64,
}

/// Centre of mass: sphere centres weighted by volume.
pub fn centre_of_mass(spheres: &[Sphere]) -> DVec3 {
    let (sum, mass) = spheres.iter().fold((DVec3::ZERO, 0.0), |(s, m), sp| {
        let v = sp.radius.powi(3);
        (s + sp.center * v, m + v)
    });
    if mass > 0.0 { sum / mass } else { DVec3::ZERO }
}

pub fn balance(
    space: &PoseSpace,
    spheres: &BodySpheres,
    actor: &PlacedActor,
    world: &[Sphere],
) -> Balance {
    let hull = convex_hull(&space.support_points(actor));
    let com = centre_of_mass(world);
    Balance {
        support_area: if hull.len() >= 3 {
            polygon_area(&hull)
        } else {
            0.0
        },
        com_margin: support_margin(&hull, [com.x, com.z]),
        self_penetration: space.self_penetration(spheres, &actor.world_from_joint),
    }
}

/// Penetration of spheres into an axis-aligned box (yaw-rotated about its centre).
pub fn box_penetration(spheres: &[Sphere], centre: DVec3, half: DVec3, yaw_degrees: f64) -> f64 {
    let (s, c) = yaw_degrees.to_radians().sin_cos();
    spheres
        .iter()
        .map(|sp| {
            let d = sp.center - centre;
            let local = DVec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
            let q = local.abs() - half;
            let outside = q.max(DVec3::ZERO).length();
            let inside = q.max_element().min(0.0);
            (sp.radius - (outside + inside)).max(0.0)
        })
        .sum()
}

/// Sum of pairwise penetration depths between different actors.
pub fn actor_penetration(worlds: &[Vec<Sphere>]) -> f64 {
    let mut total = 0.0;
    for (i, a) in worlds.iter().enumerate() {
        for b in worlds.iter().skip(i + 1) {
            total += penetration_depth(a, b);
        }
    }
    total
}

/// Eq. 3.5 for one actor: squared distance from the screen centre to the viewing cone (apex at
/// the head, axis its facing direction, half-angle `half_angle`), `None` when the cone cannot
/// reach the screen at all.
pub fn visibility(
    head: DVec3,
    facing: DVec3,
    half_angle: f64,
    screen_centre: DVec3,
    screen_normal: DVec3,
) -> Option<f64> {
    let f = facing.normalize_or_zero();
    // Towards the screen is −normal: the cone reaches it when some ray in it points that way.
    let to_screen = f.dot(-screen_normal).clamp(-1.0, 1.0).acos();
    if to_screen >= std::f64::consts::FRAC_PI_2 + half_angle {
        return None;
    }
    let d = screen_centre - head;
    let dist = d.length();
    if dist < 1e-9 {
        return Some(0.0);
    }
    let angle = (d / dist).dot(f).clamp(-1.0, 1.0).acos();
    if angle <= half_angle {
        return Some(0.0);
    }
    let off = angle - half_angle;
    let gap = if off < std::f64::consts::FRAC_PI_2 {
        dist * off.sin()
    } else {
        dist
    };
    Some(gap * gap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_hull_area_and_margins() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]];
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4);
        assert!((polygon_area(&hull) - 1.0).abs() < 1e-12);
        assert!((support_margin(&hull, [0.5, 0.5]) - 0.5).abs() < 1e-12);
        assert!((support_margin(&hull, [0.5, 0.9]) - 0.1).abs() < 1e-12);
        assert!((support_margin(&hull, [1.5, 0.5]) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn viewing_cone_distances() {
        let n = DVec3::Z; // screen at z = −1 facing +z
        let c = DVec3::new(0.0, 1.0, -1.0);
        let head = DVec3::new(0.0, 1.0, 2.0);
        // Looking straight at the screen centre: inside the cone.
        assert_eq!(visibility(head, -DVec3::Z, 0.5, c, n), Some(0.0));
        // Looking sideways (90° off) with a 30° cone: 60° off the cone, distance 3·sin 60°.
        let d = visibility(head, DVec3::X, 30f64.to_radians(), c, n).unwrap();
        assert!((d.sqrt() - 3.0 * 60f64.to_radians().sin()).abs() < 1e-9);
        // Facing the light: the cone never reaches the screen.
        assert_eq!(visibility(head, DVec3::Z, 30f64.to_radians(), c, n), None);
    }

    #[test]
    fn box_penetration_of_a_sphere_resting_inside_the_top_face() {
        let s = [Sphere {
            center: DVec3::new(0.0, 1.05, 0.0),
            radius: 0.1,
        }];
        let p = box_penetration(&s, DVec3::new(0.0, 0.5, 0.0), DVec3::splat(0.5), 0.0);
        assert!((p - 0.05).abs() < 1e-12);
    }
}
