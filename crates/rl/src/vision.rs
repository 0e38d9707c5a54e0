//! Synthetic vision for the visuomotor controller (thesis §5.3.3, Fig. 5.13): a pinhole camera
//! fixed to the creature's root renders the z-buffer depth (distance along its view axis) of
//! spherical obstacles and the ground plane, divided by the far plane, so 1 means "nothing
//! within range". Rays are cast per pixel, which for a few spheres is cheaper than rasterising.

use flight_sim::contact::Sphere;
use image::{GrayImage, Luma};
use nalgebra::{UnitQuaternion, Vector3};

/// A depth camera on the creature's root body.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthCamera {
    pub width: usize,
    pub height: usize,
    /// Horizontal field of view (radians); pixels are square.
    pub fov: f64,
    /// Depths below `near` read as `near` (the eye is inside something).
    pub near: f64,
    pub far: f64,
    /// Eye position, view axis and up direction in the root body's frame.
    pub eye: Vector3<f64>,
    pub forward: Vector3<f64>,
    pub up: Vector3<f64>,
}

impl DepthCamera {
    /// The thesis' 64 × 64 images; looking along the root's +x (the creatures' forward) with
    /// +y up, 90° field of view, 30 m range.
    pub fn creature_eye() -> DepthCamera {
        DepthCamera {
            width: 64,
            height: 64,
            fov: std::f64::consts::FRAC_PI_2,
            near: 0.05,
            far: 30.0,
            eye: Vector3::zeros(),
            forward: Vector3::x(),
            up: Vector3::y(),
        }
    }

    /// Camera axes in the body frame: (forward, up, right), orthonormal; `None` when forward
    /// and up are parallel or zero.
    fn axes(&self) -> Option<[Vector3<f64>; 3]> {
        let f = self.forward.try_normalize(1e-12)?;
        let r = f.cross(&self.up).try_normalize(1e-12)?;
        Some([f, r.cross(&f), r])
    }

    /// Ray direction of pixel (row, col) in the body frame, scaled so its forward component
    /// is 1 (the ray parameter is then the z-buffer depth).
    fn pixel_ray(&self, [f, u, r]: &[Vector3<f64>; 3], row: usize, col: usize) -> Vector3<f64> {
        let t = (0.5 * self.fov).tan();
        let x = (2.0 * (col as f64 + 0.5) / self.width as f64 - 1.0) * t;
        let y = (1.0 - 2.0 * (row as f64 + 0.5) / self.height as f64) * t * self.height as f64
            / self.width as f64;
        f + r * x + u * y
    }

    /// The depth image (row-major, top row first, width × height values in [near/far, 1])
    /// seen by a root body at `world_from_body`; `ground` is the floor height, if any.
    /// A degenerate camera (parallel forward/up, no pixels) gives an empty image.
    pub fn render(
        &self,
        world_from_body: (&UnitQuaternion<f64>, &Vector3<f64>),
        obstacles: &[Sphere],
        ground: Option<f64>,
    ) -> Vec<f32> {
        let Some(axes) = self.axes() else {
            return Vec::new();
        };
        let (rotation, position) = world_from_body;
        let eye = position + rotation * self.eye;
        let mut out = Vec::with_capacity(self.width * self.height);
        for row in 0..self.height {
            for col in 0..self.width {
                let d = rotation * self.pixel_ray(&axes, row, col);
                let mut depth = self.far;
                for s in obstacles {
                    if let Some(t) = ray_sphere(&eye, &d, s) {
                        depth = depth.min(t);
                    }
                }
                if let Some(g) = ground
                    && d.y < 0.0
                {
                    depth = depth.min(((g - eye.y) / d.y).max(0.0));
                }
                out.push((depth.clamp(self.near, self.far) / self.far) as f32);
            }
        }
        out
    }

    /// A depth image as a grey PNG-ready picture: near is white, nothing in range is black.
    pub fn picture(&self, depth: &[f32]) -> GrayImage {
        GrayImage::from_fn(self.width as u32, self.height as u32, |x, y| {
            let v = depth
                .get(y as usize * self.width + x as usize)
                .copied()
                .unwrap_or(1.0);
            Luma([((1.0 - v.clamp(0.0, 1.0)) * 255.0).round() as u8])
        })
    }
}

/// Smallest ray parameter t ≥ 0 at which eye + t·d meets the sphere (0 inside it).
fn ray_sphere(eye: &Vector3<f64>, d: &Vector3<f64>, s: &Sphere) -> Option<f64> {
    let oc = eye - s.center;
    let a = d.norm_squared();
    let b = d.dot(&oc);
    let c = oc.norm_squared() - s.radius * s.radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let disc = b * b - a * c;
    if disc < 0.0 || a <= 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(n: usize) -> DepthCamera {
        DepthCamera {
            width: n,
            height: n,
            ..DepthCamera::creature_eye()
        }
    }

    fn at(img: &[f32], cam: &DepthCamera, row: usize, col: usize) -> f64 {
        img[row * cam.width + col] as f64 * cam.far
    }

    /// A sphere of radius 2 centred 5 m ahead: the centre pixel (an odd image's centre ray is
    /// the view axis) reads 3 m; the corners see nothing.
    #[test]
    fn sphere_ahead_reads_its_near_surface() {
        let cam = camera(9);
        let s = Sphere {
            center: Vector3::new(5.0, 0.0, 0.0),
            radius: 2.0,
        };
        let img = cam.render((&UnitQuaternion::identity(), &Vector3::zeros()), &[s], None);
        assert_eq!(img.len(), 81);
        assert!((at(&img, &cam, 4, 4) - 3.0).abs() < 1e-5);
        assert_eq!(img[0], 1.0);
        // The next pixel's ray (x = tan 12.5°, inside the 23.6° silhouette) meets the sphere
        // where t² (1 + x²) − 10 t + 21 = 0.
        let x: f64 = 2.0 * 5.5 / 9.0 - 1.0;
        let a = 1.0 + x * x;
        let want = (10.0 - (100.0 - 84.0 * a).sqrt()) / (2.0 * a);
        assert!((at(&img, &cam, 4, 5) - want).abs() < 1e-4);
    }

    /// Looking level from 2 m up: the bottom row's centre ray dips by y = (1 − 1/n)·tan(fov/2),
    /// so the floor is at z-depth 2/y there; the top half sees no floor.
    #[test]
    fn floor_depth_follows_the_ray_slope() {
        let cam = camera(9);
        let img = cam.render(
            (&UnitQuaternion::identity(), &Vector3::new(0.0, 2.0, 0.0)),
            &[],
            Some(0.0),
        );
        let y = (1.0 - 1.0 / 9.0) * (0.5 * cam.fov).tan();
        assert!((at(&img, &cam, 8, 4) - 2.0 / y).abs() < 1e-4);
        assert!(img[..4 * 9].iter().all(|v| *v == 1.0));
    }

    /// The image depends only on the scene relative to the body: turning the body and the
    /// obstacles together changes nothing; an obstacle on the body's right (+z) shows in the
    /// right half.
    #[test]
    fn image_is_body_relative_and_right_is_plus_z() {
        let cam = camera(15);
        let s = Sphere {
            center: Vector3::new(6.0, 0.5, 2.5),
            radius: 1.5,
        };
        let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 0.2);
        let p = Vector3::new(1.0, 3.0, -2.0);
        let a = cam.render((&UnitQuaternion::identity(), &Vector3::zeros()), &[s], None);
        let moved = Sphere {
            center: p + q * s.center,
            radius: s.radius,
        };
        let b = cam.render((&q, &p), &[moved], None);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5);
        }
        let hits = |cols: std::ops::Range<usize>| {
            (0..15)
                .flat_map(|r| cols.clone().map(move |c| (r, c)))
                .filter(|&(r, c)| a[r * 15 + c] < 1.0)
                .count()
        };
        assert!(hits(8..15) > 0 && hits(0..7) == 0);
        assert!(
            camera(4)
                .render((&q, &p), &[], None)
                .iter()
                .all(|v| *v == 1.0)
        );
        let bad = DepthCamera {
            up: Vector3::x(),
            ..camera(4)
        };
        assert!(bad.render((&q, &p), &[s], None).is_empty());
    }
}
