//! The per-actor pose parametrization of the principal-pose search (§3.3.1): root position on
//! the stage floor and heading, plus rotation vectors of the free joints on top of the rest
//! pose, projected into the joint limits; feet put on the floor by the decoupled IK of §3.5.1.

use glam::{DQuat, DVec3};
use skeleton::ik::{IkSolver, IkTarget};
use skeleton::limits::JointLimits;
use skeleton::mesh::SkinnedMesh;
use skeleton::spheres::{BodySpheres, BoneSphere, Sphere};
use skeleton::{ForwardKinematics, Pose, RigidTransform, Skeleton};

/// Joints the optimizer turns (three rotation-vector coordinates each). The last, the root
/// ("Hips"), tilts the whole body: bending at the hips, lying down.
pub const FREE_JOINTS: [&str; 13] = [
    "LowerBack",
    "Spine1",
    "Neck",
    "LeftArm",
    "LeftForeArm",
    "RightArm",
    "RightForeArm",
    "LeftUpLeg",
    "LeftLeg",
    "RightUpLeg",
    "RightLeg",
    "Head",
    "Hips",
];
/// A body part within this height (m) of the floor rests on it (support polygon, §3.5.1).
pub const CONTACT_TOLERANCE: f64 = 0.01;
/// Root coordinates per actor: x, z on the floor and the heading (yaw, radians).
pub const ROOT_DIMS: usize = 3;

#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    #[error("the body's skeleton has no joint '{0}' (expected the canonical CMU names)")]
    MissingJoint(&'static str),
}

/// One side's leg: hip, knee, ankle and toe joints.
#[derive(Clone, Copy, Debug)]
struct Leg {
    up: usize,
    knee: usize,
    foot: usize,
    toe: usize,
}

/// The decoded pose of one actor, ready for skinning and the physics terms.
#[derive(Clone, Debug)]
pub struct PlacedActor {
    pub pose: Pose,
    pub world_from_root: RigidTransform,
    pub world_from_joint: Vec<RigidTransform>,
    /// Which feet (left, right) touch the floor.
    pub contact: [bool; 2],
    /// Body spheres other than the feet's that rest on the floor (knees, shins, buttocks,
    /// hands, a lying torso), in world space.
    pub body_contacts: Vec<Sphere>,
    /// Depth (m) of the lowest body point below the floor (0 when nothing sinks in).
    pub floor_penetration: f64,
}

/// Maps optimizer vectors to placed, limit-respecting, grounded poses.
#[derive(Clone, Debug)]
pub struct PoseSpace {
    pub skeleton: Skeleton,
    pub rest: Pose,
    pub limits: JointLimits,
    pub free: Vec<usize>,
    legs: [Leg; 2],
    /// Heights of the ankle and toe joints above the soles at rest.
    sole_offset: [f64; 2],
    /// Root height at rest, standing on the floor.
    root_height: f64,
    pub floor: f64,
    pub head: usize,
    /// The head's forward axis in its own frame (the body faces +z at rest).
    pub head_forward: DVec3,
    /// Body spheres that can rest on the floor besides the soles: all but the feet's (whose
    /// floor contact is the sole model's). Empty until [`Self::with_contact_spheres`].
    contact_spheres: Vec<BoneSphere>,
    /// Shoulder, elbow and wrist joints of the left and right arm.
    arms: [[usize; 3]; 2],
    /// Indices into `contact_spheres` of each hand's spheres.
    hand_spheres: [Vec<usize>; 2],
    /// Joints at most one bone apart (zero-length links do not count), row-major.
    near: Vec<bool>,
}

impl PoseSpace {
    pub fn new(body: &SkinnedMesh, floor: f64) -> Result<Self, ActorError> {
        let skeleton = body.skeleton.clone();
        let find = |name: &'static str| skeleton.find(name).ok_or(ActorError::MissingJoint(name));
        let free = FREE_JOINTS
            .iter()
            .map(|&n| find(n))
            .collect::<Result<Vec<_>, _>>()?;
        let leg = |side: &'static str| -> Result<Leg, ActorError> {
            Ok(match side {
                "Left" => Leg {
                    up: find("LeftUpLeg")?,
                    knee: find("LeftLeg")?,
                    foot: find("LeftFoot")?,
                    toe: find("LeftToeBase")?,
                },
                _ => Leg {
                    up: find("RightUpLeg")?,
                    knee: find("RightLeg")?,
                    foot: find("RightFoot")?,
                    toe: find("RightToeBase")?,
                },
            })
        };
        let legs = [leg("Left")?, leg("Right")?];
        let arms = [
            [find("LeftArm")?, find("LeftForeArm")?, find("LeftHand")?],
            [find("RightArm")?, find("RightForeArm")?, find("RightHand")?],
        ];
        let head = find("Head")?;
        let rest = body.rest_pose.clone();
        let mut fk = ForwardKinematics::default();
        fk.compute(&skeleton, &rest, RigidTransform::IDENTITY);
        let lowest = body
            .positions
            .iter()
            .map(|p| f64::from(p.y))
            .fold(f64::INFINITY, f64::min);
        let y = |j: usize| fk.world_from_joint.get(j).map_or(0.0, |t| t.translation.y);
        let sole_offset = [y(legs[0].foot) - lowest, y(legs[0].toe) - lowest];
        let root_y = fk.world_from_joint.first().map_or(0.0, |t| t.translation.y);
        let head_rot = fk
            .world_from_joint
            .get(head)
            .map_or(DQuat::IDENTITY, |t| t.rotation);
        Ok(Self {
            limits: JointLimits::human_default(&skeleton),
            free,
            legs,
            sole_offset,
            root_height: root_y - lowest,
            floor,
            head,
            head_forward: head_rot.inverse() * DVec3::Z,
            contact_spheres: Vec::new(),
            arms,
            hand_spheres: [Vec::new(), Vec::new()],
            near: near_joints(&skeleton),
            rest,
            skeleton,
        })
    }

    /// Lets the body spheres other than the feet's rest on the floor: the body is lowered
    /// until its lowest point (sole or sphere) touches the floor, and resting spheres join
    /// the support polygon.
    pub fn with_contact_spheres(mut self, spheres: &BodySpheres) -> Self {
        let roots: Vec<usize> = self.legs.iter().flat_map(|l| [l.foot, l.toe]).collect();
        let feet: Vec<usize> = (0..self.skeleton.len())
            .filter(|&d| roots.iter().any(|&r| d == r || self.is_below(d, r)))
            .collect();
        self.contact_spheres = spheres
            .spheres
            .iter()
            .filter(|s| !feet.contains(&s.joint))
            .copied()
            .collect();
        self.hand_spheres = self.arms.map(|[_, _, hand]| {
            (0..self.contact_spheres.len())
                .filter(|&k| {
                    self.contact_spheres
                        .get(k)
                        .is_some_and(|s| s.joint == hand || self.is_below(s.joint, hand))
                })
                .collect()
        });
        self
    }

    /// Eq. 3.6's self-penetration: summed overlap of the body spheres of bones that do not
    /// meet within one bone of each other (flesh at a joint — hip and belly in a squat,
    /// thigh and calf when kneeling — overlaps in any flexed pose and is not counted).
    pub fn self_penetration(
        &self,
        spheres: &BodySpheres,
        world_from_joint: &[RigidTransform],
    ) -> f64 {
        let n = self.skeleton.len();
        let near = |a: usize, b: usize| self.near.get(a * n + b).copied().unwrap_or(true);
        let placed: Vec<(&BoneSphere, Sphere)> = spheres
            .spheres
            .iter()
            .filter_map(|s| {
                world_from_joint.get(s.joint).map(|w| {
                    let c = w.transform_point(s.local_center);
                    (
                        s,
                        Sphere {
                            center: c,
                            radius: s.radius,
                        },
                    )
                })
            })
            .collect();
        let mut total = 0.0;
        for (i, (sa, a)) in placed.iter().enumerate() {
            for (sb, b) in placed.iter().skip(i + 1) {
                let close = sa.ends.iter().any(|&e| sb.ends.iter().any(|&f| near(e, f)));
                if !close {
                    total += (a.radius + b.radius - (a.center - b.center).length()).max(0.0);
                }
            }
        }
        total
    }

    /// Whether joint `d` lies below (is a descendant of) joint `a`.
    fn is_below(&self, d: usize, a: usize) -> bool {
        let mut j = self.skeleton.parent(d);
        while let Some(p) = j {
            if p == a {
                return true;
            }
            j = self.skeleton.parent(p);
        }
        false
    }

    /// The contact spheres of a posed body in world space.
    fn contact_world(&self, fk: &ForwardKinematics) -> Vec<Sphere> {
        self.contact_spheres
            .iter()
            .filter_map(|s| {
                fk.world_from_joint.get(s.joint).map(|w| Sphere {
                    center: w.transform_point(s.local_center),
                    radius: s.radius,
                })
            })
            .collect()
    }

    /// Height above the floor of the lowest body point: the soles and the contact spheres.
    fn lowest(&self, fk: &ForwardKinematics) -> f64 {
        let soles = self.sole_heights(fk);
        self.contact_world(fk)
            .iter()
            .map(|s| s.center.y - s.radius - self.floor)
            .fold(soles[0].min(soles[1]), f64::min)
    }

    /// Coordinates per actor.
    pub fn dims(&self) -> usize {
        ROOT_DIMS + 3 * self.free.len()
    }

    /// The parameter vector of a rest pose at `(x, z)` turned by `yaw`.
    pub fn rest_params(&self, x: f64, z: f64, yaw: f64) -> Vec<f64> {
        let mut v = vec![0.0; self.dims()];
        v[0] = x;
        v[1] = z;
        v[2] = yaw;
        v
    }

    /// Index of the first coordinate of free joint `joint` (a skeleton index), if free.
    pub fn joint_offset(&self, joint: usize) -> Option<usize> {
        self.free
            .iter()
            .position(|&j| j == joint)
            .map(|k| ROOT_DIMS + 3 * k)
    }

    /// Ankle and toe joints of the left and right foot.
    pub fn foot_joints(&self) -> [[usize; 2]; 2] {
        self.legs.map(|l| [l.foot, l.toe])
    }

    /// Coordinates that decode to `pose`'s free-joint rotations at floor point `(x, z)` turned
    /// by `yaw` (the inverse of [`Self::pose_of`] for limit-respecting rotations).
    pub fn params_of(&self, pose: &Pose, x: f64, z: f64, yaw: f64) -> Vec<f64> {
        let mut v = self.rest_params(x, z, yaw);
        for (k, &j) in self.free.iter().enumerate() {
            let (Some(rest), Some(q)) = (self.rest.rotations.get(j), pose.rotations.get(j)) else {
                continue;
            };
            let r = (rest.inverse() * *q).normalize().to_scaled_axis();
            let o = ROOT_DIMS + 3 * k;
            if let Some(slot) = v.get_mut(o..o + 3) {
                slot.copy_from_slice(&r.to_array());
            }
        }
        v
    }

    /// Decodes one actor's coordinates: rotations, limits, root on the floor, feet grounded.
    pub fn place(&self, params: &[f64], fk: &mut ForwardKinematics) -> PlacedActor {
        let at = |k: usize| params.get(k).copied().unwrap_or(0.0);
        self.place_pose(self.pose_of(params), at(0), at(1), at(2), fk)
    }

    /// The limited joint rotations of one actor's coordinates.
    pub fn pose_of(&self, params: &[f64]) -> Pose {
        let mut pose = self.rest.clone();
        for (k, &j) in self.free.iter().enumerate() {
            let o = ROOT_DIMS + 3 * k;
            let r = DVec3::new(
                params.get(o).copied().unwrap_or(0.0),
                params.get(o + 1).copied().unwrap_or(0.0),
                params.get(o + 2).copied().unwrap_or(0.0),
            );
            if let Some(q) = pose.rotations.get_mut(j) {
                let turned = *q * DQuat::from_scaled_axis(r);
                *q = self.limits.project_joint(j, turned);
            }
        }
        pose
    }

    /// Stands `pose` at floor point `(x, z)` turned by `yaw`: its lowest point (sole or body
    /// sphere) on the floor, then each foot and hand near the floor put on it by IK.
    pub fn place_pose(
        &self,
        mut pose: Pose,
        x: f64,
        z: f64,
        yaw: f64,
        fk: &mut ForwardKinematics,
    ) -> PlacedActor {
        let yaw = DQuat::from_rotation_y(yaw);
        let mut root = RigidTransform::new(yaw, DVec3::new(x, self.floor + self.root_height, z));
        fk.compute(&self.skeleton, &pose, root);
        // Lower (or raise) the body until its lowest point (a sole, a knee, a hand, the
        // buttocks, a lying torso) touches the floor.
        root.translation.y -= self.lowest(fk);
        fk.compute(&self.skeleton, &pose, root);
        // Decoupled IK: a foot or hand within reach of the floor is put on it (§3.5.1); a
        // kneeling or sitting body keeps its pose, only the limbs that nearly touch move.
        let soles = self.sole_heights(fk);
        let mut targets = Vec::new();
        let mut active = Vec::new();
        for (side, leg) in self.legs.iter().enumerate() {
            let h = soles[side];
            if h > 1e-3
                && h < 0.12
                && let Some(t) = fk.world_from_joint.get(leg.foot)
            {
                targets.push(IkTarget {
                    joint: leg.foot,
                    position: t.translation - DVec3::Y * h,
                    weight: 1.0,
                });
                active.extend([leg.up, leg.knee]);
            }
        }
        let world = self.contact_world(fk);
        for (side, [arm, fore, hand]) in self.arms.iter().copied().enumerate() {
            let h = self.hand_spheres[side]
                .iter()
                .filter_map(|&k| world.get(k))
                .map(|s| s.center.y - s.radius - self.floor)
                .fold(f64::INFINITY, f64::min);
            if h > 1e-3
                && h < 0.2
                && let Some(t) = fk.world_from_joint.get(hand)
            {
                targets.push(IkTarget {
                    joint: hand,
                    position: t.translation - DVec3::Y * h,
                    weight: 1.0,
                });
                active.extend([arm, fore]);
            }
        }
        if !targets.is_empty() {
            let solver = IkSolver {
                max_iterations: 20,
                tolerance: 2e-3,
                active_joints: Some(active),
                ..IkSolver::default()
            };
            let mut local = pose.clone();
            // The solver works without `world_from_root`: express targets in that frame.
            let root_from_world = root.inverse();
            let local_targets: Vec<IkTarget> = targets
                .iter()
                .map(|t| IkTarget {
                    position: root_from_world.transform_point(t.position),
                    ..*t
                })
                .collect();
            if solver
                .solve(
                    &self.skeleton,
                    &mut local,
                    &local_targets,
                    Some(&self.limits),
                )
                .is_ok()
            {
                pose = local;
            }
            fk.compute(&self.skeleton, &pose, root);
            // The IK may push another resting part (a knee) into the floor: lift it back out.
            let low = self.lowest(fk);
            if low < 0.0 {
                root.translation.y -= low;
                fk.compute(&self.skeleton, &pose, root);
            }
        }
        let soles = self.sole_heights(fk);
        let body_contacts: Vec<Sphere> = self
            .contact_world(fk)
            .into_iter()
            .filter(|s| s.center.y - s.radius - self.floor < CONTACT_TOLERANCE)
            .collect();
        PlacedActor {
            pose,
            world_from_root: root,
            world_from_joint: fk.world_from_joint.clone(),
            contact: [soles[0] < CONTACT_TOLERANCE, soles[1] < CONTACT_TOLERANCE],
            floor_penetration: (-self.lowest(fk)).max(0.0),
            body_contacts,
        }
    }

    /// Lowest sole height (ankle or toe) of each foot above the floor.
    fn sole_heights(&self, fk: &ForwardKinematics) -> [f64; 2] {
        self.legs.map(|leg| {
            let y = |j: usize| fk.world_from_joint.get(j).map_or(0.0, |t| t.translation.y);
            (y(leg.foot) - self.sole_offset[0]).min(y(leg.toe) - self.sole_offset[1]) - self.floor
        })
    }

    /// Floor points of the support polygon: the grounded feet (heel and toe, widened
    /// sideways) and the floor patch of each resting body sphere (the disc where the sphere
    /// lies within [`CONTACT_TOLERANCE`] of the floor, as four points).
    pub fn support_points(&self, actor: &PlacedActor) -> Vec<[f64; 2]> {
        let mut pts = Vec::new();
        for s in &actor.body_contacts {
            let gap = (s.center.y - s.radius - self.floor).max(0.0);
            let depth = (CONTACT_TOLERANCE - gap).clamp(0.0, s.radius);
            let r = (2.0 * s.radius * depth - depth * depth).max(0.0).sqrt();
            for (dx, dz) in [(r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)] {
                pts.push([s.center.x + dx, s.center.z + dz]);
            }
        }
        for (side, leg) in self.legs.iter().enumerate() {
            if !actor.contact[side] {
                continue;
            }
            let (Some(heel), Some(toe)) = (
                actor.world_from_joint.get(leg.foot),
                actor.world_from_joint.get(leg.toe),
            ) else {
                continue;
            };
            let (h, t) = (heel.translation, toe.translation);
            let along = DVec3::new(t.x - h.x, 0.0, t.z - h.z).normalize_or_zero();
            let side_dir = DVec3::new(-along.z, 0.0, along.x) * 0.045;
            let heel_back = h - along * 0.06;
            let toe_front = t + along * 0.05;
            for p in [
                heel_back + side_dir,
                heel_back - side_dir,
                toe_front + side_dir,
                toe_front - side_dir,
            ] {
                pts.push([p.x, p.z]);
            }
        }
        pts
    }
}

/// Joint pairs at most one bone apart in the skeleton tree, counting links of zero length as
/// none (row-major, `len × len`).
fn near_joints(skeleton: &Skeleton) -> Vec<bool> {
    let n = skeleton.len();
    // Ancestors of each joint with the bone count up to each.
    let chain = |j: usize| {
        let mut out = vec![(j, 0usize)];
        let (mut cur, mut d) = (j, 0);
        while let Some(p) = skeleton.parent(cur) {
            if skeleton
                .joint(cur)
                .is_some_and(|jt| jt.offset.length() > 1e-6)
            {
                d += 1;
            }
            out.push((p, d));
            cur = p;
        }
        out
    };
    let chains: Vec<Vec<(usize, usize)>> = (0..n).map(chain).collect();
    let mut near = vec![false; n * n];
    for a in 0..n {
        for b in 0..n {
            let dist = chains[a]
                .iter()
                .filter_map(|&(j, da)| chains[b].iter().find(|c| c.0 == j).map(|c| da + c.1))
                .min()
                .unwrap_or(usize::MAX);
            near[a * n + b] = dist <= 1;
        }
    }
    near
}
