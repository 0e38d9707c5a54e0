//! Orbit camera: yaw/pitch/distance around a target point, Y up, right-handed.

use glam::{Mat4, Vec3};

/// Camera orbiting `target` at `distance`; yaw about +Y, pitch above the ground plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    /// Radians about +Y; 0 looks along -Z (camera on +Z).
    pub yaw: f32,
    /// Radians; positive looks down from above.
    pub pitch: f32,
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

const PITCH_LIMIT: f32 = 1.55;
const MIN_DISTANCE: f32 = 0.05;
const MAX_DISTANCE: f32 = 500.0;

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Vec3::new(0.0, 0.9, 0.0),
            yaw: 0.5,
            pitch: 0.25,
            distance: 4.0,
            fov_y: 45f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    pub fn backward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(sy * cp, sp, cy * cp)
    }

    pub fn eye(&self) -> Vec3 {
        self.target + self.backward() * self.distance
    }

    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Perspective with wgpu's [0, 1] depth range; near/far follow the distance.
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(0.005);
        let far = self.distance * 50.0 + 50.0;
        // wgpu clip space: z in [0, 1], y up (glam's "directx" convention).
        glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far)
    }

    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        self.clip_from_view(aspect) * self.view_from_world()
    }

    /// Drag rotation; `dx`, `dy` in radians.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx;
        self.pitch = (self.pitch + dy).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Scroll zoom: positive `steps` moves closer (multiplicative, clamped).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (-steps * 0.1).exp()).clamp(MIN_DISTANCE, MAX_DISTANCE);
    }

    /// Pan by a screen drag of (`dx_px`, `dy_px`) in a view `height_px` tall: the point under
    /// the cursor at the target's depth follows the cursor.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32, height_px: f32) {
        let world_per_px = 2.0 * self.distance * (self.fov_y * 0.5).tan() / height_px.max(1.0);
        let back = self.backward();
        let right = Vec3::Y.cross(back).normalize_or_zero();
        let up = back.cross(right);
        self.target += (-right * dx_px + up * dy_px) * world_per_px;
    }

    /// Centres on a bounding box and backs off so its bounding sphere fits the view.
    pub fn frame_bounds(&mut self, min: Vec3, max: Vec3) {
        self.target = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(0.1);
        self.distance = (radius / (self.fov_y * 0.5).sin() * 1.1).clamp(MIN_DISTANCE, MAX_DISTANCE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ndc(cam: &OrbitCamera, p: Vec3) -> Vec3 {
        cam.clip_from_world(1.5).project_point3(p)
    }

    #[test]
    fn eye_is_at_distance_and_target_projects_to_centre() {
        let cam = OrbitCamera {
            target: Vec3::new(1.0, 2.0, -3.0),
            yaw: 0.7,
            pitch: -0.3,
            distance: 5.0,
            ..Default::default()
        };
        assert!((cam.eye().distance(cam.target) - 5.0).abs() < 1e-5);
        let c = ndc(&cam, cam.target);
        assert!(c.x.abs() < 1e-5 && c.y.abs() < 1e-5);
        assert!(c.z > 0.0 && c.z < 1.0, "depth {} in (0,1)", c.z);
    }

    #[test]
    fn yaw_zero_looks_down_minus_z_and_up_is_up() {
        let cam = OrbitCamera {
            target: Vec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            distance: 3.0,
            ..Default::default()
        };
        assert!(cam.eye().abs_diff_eq(Vec3::new(0.0, 0.0, 3.0), 1e-6));
        // A point above the target appears above the centre; +X appears to the right.
        assert!(ndc(&cam, Vec3::Y).y > 0.1);
        assert!(ndc(&cam, Vec3::X).x > 0.1);
        // Nearer points have smaller depth.
        assert!(ndc(&cam, Vec3::new(0.0, 0.0, 1.0)).z < ndc(&cam, Vec3::ZERO).z);
    }

    #[test]
    fn pitch_is_clamped_and_zoom_is_multiplicative() {
        let mut cam = OrbitCamera::default();
        cam.rotate(0.0, 10.0);
        assert_eq!(cam.pitch, PITCH_LIMIT);
        let d = cam.distance;
        cam.zoom(1.0);
        cam.zoom(-1.0);
        assert!((cam.distance - d).abs() < 1e-5);
        cam.zoom(1.0);
        assert!(cam.distance < d);
        cam.zoom(-1000.0);
        assert_eq!(cam.distance, MAX_DISTANCE);
    }

    #[test]
    fn pan_moves_target_with_the_cursor_in_the_view_plane() {
        let mut cam = OrbitCamera {
            target: Vec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            distance: 2.0,
            ..Default::default()
        };
        let h = 600.0;
        cam.pan(100.0, 0.0, h);
        // Dragging right moves the target left (the world follows the cursor).
        assert!(cam.target.x < 0.0 && cam.target.y.abs() < 1e-6 && cam.target.z.abs() < 1e-6);
        let expected = 100.0 * 2.0 * 2.0 * (cam.fov_y * 0.5).tan() / h;
        assert!((cam.target.x + expected).abs() < 1e-5);
        cam.pan(0.0, 50.0, h);
        assert!(cam.target.y > 0.0);
    }

    #[test]
    fn framing_a_box_keeps_all_corners_on_screen() {
        let mut cam = OrbitCamera::default();
        let (min, max) = (Vec3::new(-0.5, 0.0, -0.3), Vec3::new(0.5, 1.8, 0.3));
        cam.frame_bounds(min, max);
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            );
            let q = cam.clip_from_world(1.0).project_point3(p);
            assert!(
                q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && q.z > 0.0 && q.z < 1.0,
                "{p} -> {q}"
            );
        }
    }
}
