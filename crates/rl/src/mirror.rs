//! Left–right mirror images of flights: the creatures are symmetric about their sagittal plane
//! (x forward, y up; z to the side), so the reflection z → −z of a flight is a flight too,
//! turning the other way (symmetry augmentation, as Yu, Turk and Liu 2018 use for locomotion).
//! π then learns every turn it learns on both sides.
//!
//! Every vector of the observation is reflected in the root frame: polar ones (up, linear
//! velocity, the target) as M v with M = diag(1, 1, −1), axial ones (angular velocities) as
//! −M ω. A joint trades places with its partner (`…_l` ↔ `…_r`, others with themselves): a
//! hinge's angle becomes ∓ its partner's (− when the partner's axis is M times its own, +
//! when it is −M times it), a ball joint's rotation vector r becomes −M r of its partner's.

use crate::env::{Env, TaskKind};
use crate::replay::Transition;
use flight_sim::JointKind;
use nalgebra::Vector3;

/// Why a creature has no mirror image.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MirrorError {
    #[error("mirror: `{0}` has no partner body `{1}`")]
    NoPartner(String, String),
    #[error("mirror: the joints of `{0}` and `{1}` are not each other's mirror images")]
    Asymmetric(String, String),
    #[error("mirror: the keyframes are not left–right symmetric (step {step}, action {index})")]
    AsymmetricKeyframes { step: usize, index: usize },
    #[error("mirror: only flight without obstacles")]
    Unsupported,
}

/// A signed permutation: `out[i] = sign[i] · in[from[i]]`.
#[derive(Debug, Clone, PartialEq)]
struct SignedPermutation {
    from: Vec<usize>,
    sign: Vec<f32>,
}

impl SignedPermutation {
    fn apply(&self, x: &[f32]) -> Vec<f32> {
        self.from
            .iter()
            .zip(&self.sign)
            .map(|(&i, s)| s * x.get(i).copied().unwrap_or(0.0))
            .collect()
    }
}

/// The reflection of an [`Env`]'s observations and actions.
#[derive(Debug, Clone, PartialEq)]
pub struct Mirror {
    action: SignedPermutation,
    observation: SignedPermutation,
}

/// The name of a body's mirror partner: the `_`-separated part `l` and `r` swapped
/// (`hand_l` ↔ `hand_r`, `wing0_l_in` ↔ `wing0_r_in`); itself without one.
fn partner_name(name: &str) -> String {
    name.split('_')
        .map(|part| match part {
            "l" => "r",
            "r" => "l",
            other => other,
        })
        .collect::<Vec<_>>()
        .join("_")
}

const M: Vector3<f64> = Vector3::new(1.0, 1.0, -1.0);

/// Sign taking hinge axis `a`'s angle to the partner axis `b`'s: −1 when b = M a, +1 when
/// b = −M a.
fn hinge_sign(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<f32> {
    let c = b.dot(&a.component_mul(&M));
    if (c - 1.0).abs() < 1e-9 {
        Some(-1.0)
    } else if (c + 1.0).abs() < 1e-9 {
        Some(1.0)
    } else {
        None
    }
}

impl Mirror {
    /// The mirror of `env`'s creature, checked joint by joint and on the keyframes.
    pub fn of(env: &Env) -> Result<Mirror, MirrorError> {
        if env.kind != TaskKind::Flight || env.obstacles.is_some() {
            return Err(MirrorError::Unsupported);
        }
        let model = &env.sim.model;
        let actuated: Vec<_> = model.bodies.iter().filter(|b| b.joint.actuated).collect();
        // Action-layout offset of every actuated body.
        let mut offsets = Vec::with_capacity(actuated.len());
        let mut n = 0;
        for b in &actuated {
            offsets.push(n);
            n += b.joint.kind.nv();
        }
        let mut from = vec![0; n];
        let mut sign = vec![1.0f32; n];
        for (k, b) in actuated.iter().enumerate() {
            let want = partner_name(&b.name);
            let j = actuated
                .iter()
                .position(|p| p.name == want)
                .ok_or_else(|| MirrorError::NoPartner(b.name.clone(), want.clone()))?;
            let (mine, theirs) = (offsets.get(k).copied(), offsets.get(j).copied());
            let (Some(mine), Some(theirs), Some(p)) = (mine, theirs, actuated.get(j)) else {
                return Err(MirrorError::NoPartner(b.name.clone(), want));
            };
            let asym = || MirrorError::Asymmetric(b.name.clone(), p.name.clone());
            let signs: Vec<f32> = match (&b.joint.kind, &p.joint.kind) {
                (JointKind::Ball, JointKind::Ball) => vec![-1.0, -1.0, 1.0],
                (JointKind::Revolute { axis: a }, JointKind::Revolute { axis: c }) => {
                    vec![hinge_sign(a, c).ok_or_else(asym)?]
                }
                (JointKind::Universal { axes: a }, JointKind::Universal { axes: c }) => vec![
                    hinge_sign(&a[0], &c[0]).ok_or_else(asym)?,
                    hinge_sign(&a[1], &c[1]).ok_or_else(asym)?,
                ],
                _ => return Err(asym()),
            };
            for (d, s) in signs.iter().enumerate() {
                if let (Some(f), Some(g)) = (from.get_mut(mine + d), sign.get_mut(mine + d)) {
                    *f = theirs + d;
                    *g = *s;
                }
            }
        }
        let action = SignedPermutation { from, sign };
        for (step, base) in env.base.iter().enumerate() {
            let b: Vec<f32> = base.iter().map(|x| *x as f32).collect();
            let m = action.apply(&b);
            if let Some(index) = (0..b.len()).find(|&i| (m[i] - b[i]).abs() > 1e-5) {
                return Err(MirrorError::AsymmetricKeyframes { step, index });
            }
        }
        // Observation (Env::observe): up, angular and linear root velocity, height, pose,
        // joint rates, phase, target.
        let polar = [(0, 1.0), (1, 1.0), (2, -1.0)];
        let axial = [(0, -1.0), (1, -1.0), (2, 1.0)];
        let mut of = SignedPermutation {
            from: Vec::new(),
            sign: Vec::new(),
        };
        let push_vector = |of: &mut SignedPermutation, base: usize, signs: &[(usize, f32)]| {
            for (i, s) in signs {
                of.from.push(base + i);
                of.sign.push(*s);
            }
        };
        push_vector(&mut of, 0, &polar);
        push_vector(&mut of, 3, &axial);
        push_vector(&mut of, 6, &polar);
        of.from.push(9);
        of.sign.push(1.0);
        for block in [10, 10 + n] {
            of.from.extend(action.from.iter().map(|i| block + i));
            of.sign.extend_from_slice(&action.sign);
        }
        let phase = 10 + 2 * n;
        of.from.extend([phase, phase + 1]);
        of.sign.extend([1.0, 1.0]);
        push_vector(&mut of, phase + 2, &polar);
        let d = env.dims();
        if of.from.len() != d.dynamic + d.task || action.from.len() != d.action {
            return Err(MirrorError::Unsupported);
        }
        Ok(Mirror {
            action,
            observation: of,
        })
    }

    /// The mirror image of an action (normalized units).
    pub fn action(&self, a: &[f32]) -> Vec<f32> {
        self.action.apply(a)
    }

    /// The mirror image of an observation.
    pub fn observation(&self, s: &[f32]) -> Vec<f32> {
        self.observation.apply(s)
    }

    /// The mirror image of an experience tuple (the rewards are symmetric).
    pub fn transition(&self, t: &Transition) -> Transition {
        Transition {
            s: self.observation(&t.s),
            a: self.action(&t.a),
            r: t.r,
            s2: self.observation(&t.s2),
            done: t.done,
        }
    }
}

/// A side of the root frame (x forward, y up): right is +z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    fn sign(self) -> f32 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }
}

/// A left–right symmetric policy made from π by reflection (Yu, Turk & Liu 2018 build
/// symmetry into their locomotion policies): while the target lies on `side` of the root frame
/// (or straight ahead), π's own action; on the other side, the mirror image of π's action in the
/// mirrored state. Every turn is then flown the way π flies it toward `side`.
#[derive(Debug, Clone, PartialEq)]
pub struct SymmetricPolicy {
    pub mirror: Mirror,
    pub side: Side,
    /// Index of the target's root-frame z in the observation.
    target_z: usize,
}

impl SymmetricPolicy {
    pub fn new(env: &Env, side: Side) -> Result<SymmetricPolicy, MirrorError> {
        Ok(SymmetricPolicy {
            mirror: Mirror::of(env)?,
            side,
            target_z: env.dims().dynamic + 2,
        })
    }

    /// Whether observation `s` is flown by reflection (its target on the other side).
    pub fn reflects(&self, s: &[f32]) -> bool {
        s.get(self.target_z)
            .is_some_and(|z| z * self.side.sign() < 0.0)
    }

    /// `t` in the canonical frame, every state with its target on π's side: state and action
    /// reflected when the state's target is on the other side, the next state when its own
    /// is (the rewards, and so the values, are symmetric).
    pub fn canonical(&self, t: &Transition) -> Transition {
        let (s, a) = if self.reflects(&t.s) {
            (self.mirror.observation(&t.s), self.mirror.action(&t.a))
        } else {
            (t.s.clone(), t.a.clone())
        };
        let s2 = if self.reflects(&t.s2) {
            self.mirror.observation(&t.s2)
        } else {
            t.s2.clone()
        };
        Transition {
            s,
            a,
            r: t.r,
            s2,
            done: t.done,
        }
    }

    /// The action of one observation `s`.
    pub fn action(
        &self,
        policy: &crate::mlp::Mlp,
        s: &[f32],
        ws: &mut crate::mlp::Workspace,
    ) -> Result<Vec<f32>, crate::mlp::MlpError> {
        if self.reflects(s) {
            let a = crate::dql::policy_actions(policy, &self.mirror.observation(s), 1, ws)?;
            Ok(self.mirror.action(&a))
        } else {
            crate::dql::policy_actions(policy, s, 1, ws)
        }
    }
}

/// The reflection of world point `p` about the vertical plane through `start` along x.
pub fn reflect_point(start: &Vector3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(p.x, p.y, 2.0 * start.z - p.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::open_loop;
    use rand::{Rng, SeedableRng};

    fn dragon(horizon: usize) -> Env {
        crate::env::tests::flight_env("dragon_light", "energetic", horizon)
    }

    /// The claim, checked by flying: lopsided actions and their mirror images, towards a
    /// target and its reflection, give observations that are each other's mirror images.
    #[test]
    fn a_mirrored_flight_is_the_flight_of_the_mirrored_actions() {
        let env = dragon(8);
        let mirror = Mirror::of(&env).unwrap();
        let na = env.dims().action;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let actions: Vec<f32> = (0..8 * na).map(|_| rng.random_range(-0.3..0.3)).collect();
        let mirrored: Vec<f32> = actions.chunks(na).flat_map(|a| mirror.action(a)).collect();
        let goal = env.start() + Vector3::new(18.0, 2.0, 6.0);
        let a = open_loop(&mut env.clone(), goal, &actions);
        let b = open_loop(
            &mut env.clone(),
            reflect_point(&env.start(), &goal),
            &mirrored,
        );
        assert!(!a.fell && !b.fell);
        assert_eq!(a.transitions.len(), b.transitions.len());
        let p = a.root_frames.last().unwrap().position;
        let q = b.root_frames.last().unwrap().position;
        assert!(
            (p.z - env.start().z).abs() > 0.5,
            "the lopsided flight turns: {p:?}"
        );
        assert!(
            (reflect_point(&env.start(), &p) - q).norm() < 1e-3,
            "{p:?} {q:?}"
        );
        for (t, (x, y)) in a.transitions.iter().zip(&b.transitions).enumerate() {
            let m = mirror.transition(x);
            for (i, (u, v)) in m.s.iter().zip(&y.s).enumerate() {
                assert!((u - v).abs() < 1e-3, "step {t}, state {i}: {u} against {v}");
            }
            assert!((x.r - y.r).abs() <= 1e-3 * x.r.abs().max(1.0), "step {t}");
        }
    }

    /// The symmetric policy is π on its side and π's mirror image on the other, so its flight
    /// to a target's reflection is the reflection of its flight to the target, whatever π.
    #[test]
    fn a_symmetric_policy_flies_mirror_images_to_mirrored_targets() {
        let env = dragon(8);
        let (spec, _) = crate::dql::network_specs(&env, 32);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let policy = crate::mlp::Mlp::new(&spec, &mut rng).unwrap();
        let mut ws = crate::mlp::Workspace::default();
        for side in [Side::Left, Side::Right] {
            let sym = SymmetricPolicy::new(&env, side).unwrap();
            let goal = env.start() + Vector3::new(18.0, 1.0, 7.0);
            let flights: Vec<_> = [goal, reflect_point(&env.start(), &goal)]
                .iter()
                .map(|g| {
                    let actor = crate::dql::Actor {
                        policy: &policy,
                        symmetric: Some(&sym),
                    };
                    crate::dql::evaluation_episodes(actor, &env, std::slice::from_ref(g)).remove(0)
                })
                .collect();
            let (a, b) = (&flights[0], &flights[1]);
            assert_eq!(a.transitions.len(), b.transitions.len(), "{side:?}");
            assert!(
                a.transitions.len() >= 4,
                "{side:?}: {} steps",
                a.transitions.len()
            );
            let mut own = 0;
            for (t, (x, y)) in a.transitions.iter().zip(&b.transitions).enumerate() {
                let m = sym.mirror.transition(x);
                for (u, v) in m.s.iter().zip(&y.s).chain(m.a.iter().zip(&y.a)) {
                    assert!((u - v).abs() < 1e-3, "{side:?}, step {t}: {u} against {v}");
                }
                // On its side the action is π's own, on the other the mirror image.
                let pi = crate::dql::policy_actions(&policy, &x.s, 1, &mut ws).unwrap();
                let expected = if sym.reflects(&x.s) {
                    let m = crate::dql::policy_actions(
                        &policy,
                        &sym.mirror.observation(&x.s),
                        1,
                        &mut ws,
                    )
                    .unwrap();
                    sym.mirror.action(&m)
                } else {
                    own += 1;
                    pi.clone()
                };
                let clipped: Vec<f32> = expected
                    .iter()
                    .map(|v| v.clamp(-crate::env::ACTION_BOUND, crate::env::ACTION_BOUND))
                    .collect();
                assert_eq!(x.a, clipped, "{side:?}, step {t}");
            }
            // The target starts at +z, on the right: π's own action first there, a reflected
            // one on the left.
            assert_eq!(sym.reflects(&a.transitions[0].s), side == Side::Left);
            assert!(own > 0, "{side:?}");
        }
    }

    /// Every shipped keyframe set is left–right symmetric but two.
    #[test]
    fn every_shipped_flight_has_a_mirror_image() {
        let dir = skeleton::data::workspace_root().join("assets/creatures");
        let mut checked = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let Some(keys) = name.strip_suffix(".keyframes.json") else {
                continue;
            };
            let creature = keys.split('.').next().unwrap();
            let model = flight_sim::Model::load(&dir.join(format!("{creature}.json"))).unwrap();
            let kf = flight_sim::Keyframes::load(&path, &model).unwrap();
            let env = Env::flight(model, &kf, 4);
            let mirror = Mirror::of(&env);
            // The spore's four wings are named by direction (px, nx, pz, nz), not by side;
            // the twisting worm bends its body to one side and then the other.
            if keys == "spore.flap" || keys == "worm.twisting" {
                assert!(mirror.is_err(), "{name}");
                continue;
            }
            let m = mirror.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(
                m.action(&vec![0.0; env.dims().action]).len(),
                env.dims().action
            );
            checked += 1;
        }
        assert_eq!(checked, 13, "keyframe sets with a mirror image");
    }

    #[test]
    fn partners_swap_their_side() {
        assert_eq!(partner_name("hand_l"), "hand_r");
        assert_eq!(partner_name("wing0_r_in"), "wing0_l_in");
        assert_eq!(partner_name("trunk2"), "trunk2");
        assert_eq!(partner_name("tail_wing"), "tail_wing");
    }

    #[test]
    fn mirroring_twice_is_the_identity_and_the_keyframes_are_their_own_image() {
        let env = dragon(4);
        let mirror = Mirror::of(&env).unwrap();
        let mut e = env.clone();
        e.reset(env.start() + Vector3::new(20.0, 1.0, -3.0))
            .unwrap();
        let mut s = Vec::new();
        e.observe(&mut s);
        assert_eq!(mirror.observation(&mirror.observation(&s)), s);
        let a: Vec<f32> = (0..env.dims().action).map(|i| i as f32 * 0.1).collect();
        assert_eq!(mirror.action(&mirror.action(&a)), a);
        assert_ne!(mirror.action(&a), a);
        // A creature whose keyframes lean to one side has no mirror image.
        let na = env.dims().action;
        let unit = |i: usize| {
            (0..na)
                .map(|j| f32::from(u8::from(i == j)))
                .collect::<Vec<_>>()
        };
        let i = (0..na)
            .find(|&i| mirror.action(&unit(i)) != unit(i))
            .unwrap();
        let mut lopsided = env.clone();
        lopsided.base[1][i] += 0.3;
        assert!(matches!(
            Mirror::of(&lopsided),
            Err(MirrorError::AsymmetricKeyframes { step: 1, .. })
        ));
    }
}
