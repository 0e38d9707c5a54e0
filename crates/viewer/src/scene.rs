//! What the viewer plays: an animated triangle mesh plus its joint skeleton.
//!
//! [`ViewerScene`] hides where the data comes from: the procedural demo figure here, or a BVH
//! motion skinned onto the glTF body (`load.rs`).

use glam::{DQuat, DVec3, Vec3};
use skeleton::{Joint, Motion, Pose, RigidTransform, Skeleton, forward_kinematics};

/// An animation source: a motion plus how its joints deform a triangle mesh.
pub trait Animation: Send {
    /// The motion being played (on the skeleton that deforms the mesh).
    fn motion(&self) -> &Motion;
    /// Triangle list into the vertices of [`Animation::skin`].
    fn indices(&self) -> &[u32];
    /// Mesh vertex positions for one frame's `world_from_joint`.
    fn skin(&self, world_from_joint: &[RigidTransform]) -> Vec<Vec3>;

    fn frame_count(&self) -> usize {
        self.motion().frame_count()
    }

    /// Seconds per frame.
    fn frame_time(&self) -> f64 {
        self.motion().frame_time
    }

    /// `world_from_joint` of `frame` (empty past the end).
    fn world_from_joint(&self, frame: usize) -> Vec<RigidTransform> {
        let motion = self.motion();
        motion
            .poses
            .get(frame)
            .map(|pose| forward_kinematics(&motion.skeleton, pose))
            .unwrap_or_default()
    }

    fn skinned_vertices(&self, frame: usize) -> Vec<Vec3> {
        self.skin(&self.world_from_joint(frame))
    }

    fn joint_positions(&self, frame: usize) -> Vec<Vec3> {
        self.world_from_joint(frame)
            .iter()
            .map(|t| t.translation.as_vec3())
            .collect()
    }

    /// Parent/child joint pairs, drawn as the skeleton overlay.
    fn bones(&self) -> Vec<[usize; 2]> {
        let s = &self.motion().skeleton;
        (0..s.len())
            .filter_map(|j| s.parent(j).map(|p| [p, j]))
            .collect()
    }
}

/// A named animation ready for the viewer.
pub struct ViewerScene {
    pub name: String,
    animation: Box<dyn Animation>,
}

impl ViewerScene {
    pub fn new(name: impl Into<String>, animation: Box<dyn Animation>) -> Self {
        Self {
            name: name.into(),
            animation,
        }
    }

    pub fn frames(&self) -> usize {
        self.animation.frame_count()
    }

    pub fn frame_time(&self) -> f64 {
        self.animation.frame_time()
    }

    pub fn indices(&self) -> &[u32] {
        self.animation.indices()
    }

    pub fn skinned_vertices(&self, frame: usize) -> Vec<Vec3> {
        self.animation
            .skinned_vertices(frame.min(self.frames().saturating_sub(1)))
    }

    pub fn joint_positions(&self, frame: usize) -> Vec<Vec3> {
        self.animation
            .joint_positions(frame.min(self.frames().saturating_sub(1)))
    }

    pub fn bones(&self) -> Vec<[usize; 2]> {
        self.animation.bones()
    }

    /// Axis-aligned bounds of the mesh over a few sampled frames.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let n = self.frames();
        let samples = [0, n / 4, n / 2, 3 * n / 4, n.saturating_sub(1)];
        let mut out: Option<(Vec3, Vec3)> = None;
        for f in samples {
            for p in self.skinned_vertices(f) {
                out = Some(match out {
                    None => (p, p),
                    Some((lo, hi)) => (lo.min(p), hi.max(p)),
                });
            }
        }
        out
    }
}

pub use skeleton::mesh::vertex_normals;

/// Procedural walking stick figure: one box per bone, each rigidly bound to its parent joint.
pub struct DemoFigure {
    motion: Motion,
    /// Vertex position in its joint's local frame, and that joint.
    local_vertices: Vec<(DVec3, usize)>,
    indices: Vec<u32>,
}

impl DemoFigure {
    pub const FRAMES: usize = 60;
    pub const FPS: f64 = 30.0;

    pub fn new() -> Self {
        let skeleton = demo_skeleton();
        let poses = (0..Self::FRAMES)
            .map(|f| demo_pose(&skeleton, f as f64 / Self::FRAMES as f64))
            .collect();
        let mut local_vertices = Vec::new();
        let mut indices = Vec::new();
        for (j, joint) in skeleton.joints().iter().enumerate() {
            // A bone from this joint to each child, or to its end site.
            let mut tips: Vec<DVec3> = skeleton
                .children(j)
                .filter_map(|c| skeleton.joint(c).map(|cj| cj.offset))
                .collect();
            if let Some(end) = joint.end_site {
                tips.push(end);
            }
            for tip in tips {
                if tip.length() > 1e-6 {
                    push_box(&mut local_vertices, &mut indices, j, tip);
                }
            }
        }
        Self {
            motion: Motion {
                skeleton,
                poses,
                frame_time: 1.0 / Self::FPS,
            },
            local_vertices,
            indices,
        }
    }
}

impl Default for DemoFigure {
    fn default() -> Self {
        Self::new()
    }
}

impl Animation for DemoFigure {
    fn motion(&self) -> &Motion {
        &self.motion
    }

    fn indices(&self) -> &[u32] {
        &self.indices
    }

    fn skin(&self, world_from_joint: &[RigidTransform]) -> Vec<Vec3> {
        self.local_vertices
            .iter()
            .map(|(p, j)| match world_from_joint.get(*j) {
                Some(t) => t.transform_point(*p).as_vec3(),
                None => p.as_vec3(),
            })
            .collect()
    }
}

/// Appends a box around the segment 0 → `tip` (in joint `joint`'s frame), 4 vertices per face.
fn push_box(verts: &mut Vec<(DVec3, usize)>, indices: &mut Vec<u32>, joint: usize, tip: DVec3) {
    let len = tip.length();
    let d = tip / len;
    let helper = if d.y.abs() < 0.9 { DVec3::Y } else { DVec3::X };
    let u = d.cross(helper).normalize();
    let w = d.cross(u);
    let hw = (len * 0.18).clamp(0.025, 0.07);
    // Corner k: bit 0 → along the bone, bit 1 → +u, bit 2 → +w.
    let corner = |k: usize| -> DVec3 {
        let t = if k & 1 == 0 { 0.0 } else { len };
        let su = if k & 2 == 0 { -hw } else { hw };
        let sw = if k & 4 == 0 { -hw } else { hw };
        d * t + u * su + w * sw
    };
    // Faces as corner quads, wound counter-clockwise seen from outside.
    const FACES: [[usize; 4]; 6] = [
        [0, 2, 6, 4], // t = 0 end
        [1, 5, 7, 3], // t = len end
        [0, 4, 5, 1], // -u
        [2, 3, 7, 6], // +u
        [0, 1, 3, 2], // -w
        [4, 6, 7, 5], // +w
    ];
    for face in FACES {
        let base = verts.len() as u32;
        let quad = face.map(corner);
        // Orient by the geometric outward direction so winding is right whatever the basis.
        let centre = (quad[0] + quad[1] + quad[2] + quad[3]) * 0.25;
        let outward = centre - d * (len * 0.5);
        let normal = (quad[1] - quad[0]).cross(quad[2] - quad[0]);
        let flip = normal.dot(outward) < 0.0;
        for p in quad {
            verts.push((p, joint));
        }
        let tri = if flip {
            [0, 2, 1, 0, 3, 2]
        } else {
            [0, 1, 2, 0, 2, 3]
        };
        indices.extend(tri.iter().map(|i| base + i));
    }
}

fn demo_skeleton() -> Skeleton {
    let j = |name: &str, parent: Option<usize>, offset: [f64; 3], end: Option<[f64; 3]>| Joint {
        name: name.to_owned(),
        parent,
        offset: DVec3::from(offset),
        end_site: end.map(DVec3::from),
    };
    let joints = vec![
        j("Hips", None, [0.0, 0.95, 0.0], None),     // 0
        j("Spine", Some(0), [0.0, 0.12, 0.0], None), // 1
        j("Chest", Some(1), [0.0, 0.22, 0.0], None), // 2
        j("Neck", Some(2), [0.0, 0.2, 0.0], None),   // 3
        j("Head", Some(3), [0.0, 0.08, 0.0], Some([0.0, 0.2, 0.0])), // 4
        j("LeftArm", Some(2), [0.18, 0.16, 0.0], None), // 5
        j("LeftForeArm", Some(5), [0.28, 0.0, 0.0], None), // 6
        j("LeftHand", Some(6), [0.25, 0.0, 0.0], Some([0.1, 0.0, 0.0])), // 7
        j("RightArm", Some(2), [-0.18, 0.16, 0.0], None), // 8
        j("RightForeArm", Some(8), [-0.28, 0.0, 0.0], None), // 9
        j(
            "RightHand",
            Some(9),
            [-0.25, 0.0, 0.0],
            Some([-0.1, 0.0, 0.0]),
        ), // 10
        j("LeftUpLeg", Some(0), [0.1, -0.05, 0.0], None), // 11
        j("LeftLeg", Some(11), [0.0, -0.42, 0.0], None), // 12
        j(
            "LeftFoot",
            Some(12),
            [0.0, -0.42, 0.0],
            Some([0.0, -0.04, 0.14]),
        ), // 13
        j("RightUpLeg", Some(0), [-0.1, -0.05, 0.0], None), // 14
        j("RightLeg", Some(14), [0.0, -0.42, 0.0], None), // 15
        j(
            "RightFoot",
            Some(15),
            [0.0, -0.42, 0.0],
            Some([0.0, -0.04, 0.14]),
        ), // 16
    ];
    // The joint table above is well formed (parents first), so this cannot fail.
    Skeleton::new(joints).unwrap_or_else(|e| panic!("demo skeleton is invalid: {e}"))
}

/// Walk-cycle pose at phase `t` in [0, 1).
fn demo_pose(skeleton: &Skeleton, t: f64) -> Pose {
    let a = std::f64::consts::TAU * t;
    let mut pose = Pose::identity(skeleton.len());
    let rx = |angle: f64| DQuat::from_rotation_x(angle);
    let rz = |angle: f64| DQuat::from_rotation_z(angle);
    let swing = 0.5 * a.sin();
    let set = |pose: &mut Pose, i: usize, q: DQuat| {
        if let Some(r) = pose.rotations.get_mut(i) {
            *r = q;
        }
    };
    set(&mut pose, 0, DQuat::from_rotation_y(0.15 * a.sin()));
    set(&mut pose, 5, rz(-1.2) * rx(swing));
    set(&mut pose, 6, DQuat::from_rotation_y(0.4 + 0.3 * a.sin()));
    set(&mut pose, 8, rz(1.2) * rx(-swing));
    set(&mut pose, 9, DQuat::from_rotation_y(-0.4 - 0.3 * a.sin()));
    set(&mut pose, 11, rx(-swing));
    set(&mut pose, 12, rx(0.6 * (0.5 + 0.5 * (a + 1.0).sin())));
    set(&mut pose, 14, rx(swing));
    set(
        &mut pose,
        15,
        rx(0.6 * (0.5 + 0.5 * (a + 1.0 + std::f64::consts::PI).sin())),
    );
    pose.root_translation = DVec3::new(0.0, 0.03 * (2.0 * a).cos(), 0.0);
    pose
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_box_mesh_is_closed_and_outward_facing() {
        let demo = DemoFigure::new();
        let scene = ViewerScene::new("demo", Box::new(DemoFigure::new()));
        let v = scene.skinned_vertices(0);
        let idx = scene.indices();
        assert_eq!(idx.len() % 3, 0);
        assert!(idx.iter().all(|&i| (i as usize) < v.len()));
        // 16 bones + 5 end sites (head, hands, feet) = 21 boxes of 24 vertices.
        assert_eq!(v.len(), 21 * 24);
        // Each box has positive signed volume (divergence theorem) when faces point outwards.
        for b in 0..21 {
            let tris = &idx[b * 36..(b + 1) * 36];
            let vol: f32 = tris
                .chunks_exact(3)
                .map(|t| v[t[0] as usize].dot(v[t[1] as usize].cross(v[t[2] as usize])) / 6.0)
                .sum();
            assert!(vol > 0.0, "box {b} volume {vol}");
        }
        assert_eq!(demo.bones().len(), 16);
    }

    #[test]
    fn demo_figure_stands_on_the_ground_and_moves() {
        let scene = ViewerScene::new("demo", Box::new(DemoFigure::new()));
        let (lo, hi) = scene.bounds().unwrap();
        assert!(
            lo.y > -0.1 && lo.y < 0.1,
            "feet near the ground, min y {}",
            lo.y
        );
        assert!(hi.y > 1.6 && hi.y < 2.0, "head height {}", hi.y);
        let a = scene.joint_positions(0);
        let b = scene.joint_positions(DemoFigure::FRAMES / 4);
        assert!(a[7].distance(b[7]) > 0.05, "hand moves between frames");
        // Bone lengths are preserved by FK.
        for [p, c] in scene.bones() {
            assert!((a[p].distance(a[c]) - b[p].distance(b[c])).abs() < 1e-4);
        }
    }

    #[test]
    fn normals_of_a_unit_square_point_up() {
        let p = [Vec3::ZERO, Vec3::Z, Vec3::X + Vec3::Z, Vec3::X];
        let n = vertex_normals(&p, &[0, 1, 2, 0, 2, 3]);
        for n in n {
            assert!(n.abs_diff_eq(Vec3::Y, 1e-6), "{n}");
        }
    }
}
