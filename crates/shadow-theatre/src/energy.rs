//! The energy of Eq. 3.1 for a batch of candidates: shadow terms (Eqs. 3.2–3.4) from a
//! [`ShadowBackend`], visibility (3.5), physics (3.6) and hints (3.7) on the CPU.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use shadow_raster::eval::{
    CostTarget, EvalRequest, RawEval, ShadowBackend, ShadowError, ShadowTerms,
};
use shadow_raster::scene::{PoseBatch, SceneError, ShadowScene};
use shadow_raster::stage::Stage;
use skeleton::spheres::{BodySpheres, Sphere};
use skeleton::{ForwardKinematics, RigidTransform};

use crate::actor::{PlacedActor, PoseSpace};
use crate::physics::{actor_penetration, balance, box_penetration, visibility};

/// Weights w1…w12 of Eqs. 3.2–3.7. Defaults equalize the terms over their ranges on the default
/// stage (§3.6): one pixel² of mean contour distance ≈ 1 % of coverage ≈ 1 cm of missing COM
/// margin ≈ 2 cm of penetration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnergyWeights {
    /// Mean squared contour distance (px²), normal difference, curvature difference (1/px²).
    pub contour_position: f64,
    pub contour_normal: f64,
    pub contour_curvature: f64,
    /// (Area(T \ S) + Area(S \ T)) / Area(T).
    pub coverage: f64,
    /// Owner changes along the target contour.
    pub coherence: f64,
    /// Squared distance (m²) of the screen centre to each viewing cone.
    pub visibility: f64,
    /// Viewing-cone half-angle, degrees.
    pub view_half_angle_degrees: f64,
    /// Depth (m) of the lowest body point (sole or body sphere) below the floor.
    pub dist_floor: f64,
    /// Support polygon area below `min_support_area` (m²).
    pub support_area: f64,
    pub min_support_area: f64,
    /// COM margin below `min_com_margin` (m).
    pub com_margin: f64,
    pub min_com_margin: f64,
    /// Sphere penetration depth between actors, with props, and within an actor (m).
    pub penetration: f64,
    pub prop_penetration: f64,
    pub self_penetration: f64,
    /// Squared pixel distance of each hint point to its nearest body part.
    pub hint: f64,
    /// Per actor, the shortfall of its shadow area below `min_presence` × target area / actors
    /// (a fraction; not in the thesis: every actor who joins must help cast the shape, Strategy 5).
    pub presence: f64,
    pub min_presence: f64,
}

impl Default for EnergyWeights {
    fn default() -> Self {
        Self {
            contour_position: 0.02,
            contour_normal: 0.5,
            contour_curvature: 0.5,
            coverage: 4.0,
            coherence: 0.01,
            visibility: 0.05,
            view_half_angle_degrees: 75.0,
            dist_floor: 10.0,
            support_area: 200.0,
            min_support_area: 0.02,
            com_margin: 40.0,
            min_com_margin: 0.02,
            penetration: 20.0,
            prop_penetration: 20.0,
            self_penetration: 2.0,
            hint: 0.01,
            presence: 1.0,
            min_presence: 0.25,
        }
    }
}

/// A hint of Eq. 3.7: a target contour point (pixels) and the joints that may reach it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hint {
    pub point: [f64; 2],
    pub joints: Vec<String>,
}

/// The unweighted terms of one candidate.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EnergyTerms {
    pub contour_position: f64,
    pub contour_normal: f64,
    pub contour_curvature: f64,
    pub coverage: f64,
    pub coherence: f64,
    pub visibility: f64,
    pub dist_floor: f64,
    pub support_area: f64,
    pub com_margin: f64,
    pub penetration: f64,
    pub prop_penetration: f64,
    pub self_penetration: f64,
    pub hint: f64,
    pub presence: f64,
    /// Not energies: the solution figures.
    pub iou: f64,
    pub min_com_margin: f64,
}

impl EnergyTerms {
    pub fn weighted(&self, w: &EnergyWeights) -> BTreeMap<String, f64> {
        [
            (
                "contour_position",
                w.contour_position * self.contour_position,
            ),
            ("contour_normal", w.contour_normal * self.contour_normal),
            (
                "contour_curvature",
                w.contour_curvature * self.contour_curvature,
            ),
            ("coverage", w.coverage * self.coverage),
            ("coherence", w.coherence * self.coherence),
            ("visibility", w.visibility * self.visibility),
            ("dist_floor", w.dist_floor * self.dist_floor),
            ("support_area", w.support_area * self.support_area),
            ("com_margin", w.com_margin * self.com_margin),
            ("penetration", w.penetration * self.penetration),
            (
                "prop_penetration",
                w.prop_penetration * self.prop_penetration,
            ),
            (
                "self_penetration",
                w.self_penetration * self.self_penetration,
            ),
            ("hint", w.hint * self.hint),
            ("presence", w.presence * self.presence),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect()
    }

    pub fn total(&self, w: &EnergyWeights) -> f64 {
        self.weighted(w).values().sum()
    }
}

/// The terms of Eqs. 3.5–3.6 that depend on one actor alone (unweighted).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActorTerms {
    /// Shortfalls below the minimum support area (m²) and COM margin (m).
    pub support_area: f64,
    pub com_margin: f64,
    /// The COM margin itself (m).
    pub com_margin_m: f64,
    pub self_penetration: f64,
    pub visibility: f64,
    pub prop_penetration: f64,
    /// Depth (m) of the body below the floor.
    pub dist_floor: f64,
}

impl ActorTerms {
    pub fn weighted(&self, w: &EnergyWeights) -> f64 {
        w.dist_floor * self.dist_floor
            + w.visibility * self.visibility
            + w.support_area * self.support_area
            + w.com_margin * self.com_margin
            + w.prop_penetration * self.prop_penetration
            + w.self_penetration * self.self_penetration
    }
}

/// One evaluated candidate.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub energy: f64,
    pub terms: EnergyTerms,
    pub actors: Vec<PlacedActor>,
    pub raw: RawEval,
}

/// Everything fixed during a solve: stage, shadow scene, target, pose space, spheres.
#[derive(Clone)]
pub struct Problem {
    pub stage: Stage,
    pub scene: ShadowScene,
    pub target: CostTarget,
    pub space: PoseSpace,
    pub spheres: BodySpheres,
    pub weights: EnergyWeights,
    /// Hint points (pixels) with the skeleton joints that may reach them.
    pub hints: Vec<([f64; 2], Vec<usize>)>,
    /// Sphere self-overlap of the rest pose (neighbouring bones' spheres touch at rest); only
    /// overlap beyond it counts as self-penetration.
    pub rest_self_penetration: f64,
}

/// Energy of a candidate whose pose leaves the fixed-point range of the shadow backends.
pub const INVALID_ENERGY: f64 = 1e9;

#[derive(Debug, thiserror::Error)]
pub enum EnergyError {
    #[error(transparent)]
    Shadow(#[from] ShadowError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Actor(#[from] crate::actor::ActorError),
    #[error("body spheres: {0}")]
    Spheres(#[from] skeleton::spheres::SphereError),
    #[error("hint {index}: no joint named '{joint}'")]
    HintJoint { index: usize, joint: String },
}

impl Problem {
    /// `body` gives the rig, spheres and pose space; `shadow_body` (e.g. a decimated copy of
    /// it) casts the shadows. Contour samples every `spacing` pixels.
    pub fn new(
        stage: &Stage,
        body: &skeleton::mesh::SkinnedMesh,
        shadow_body: &skeleton::mesh::SkinnedMesh,
        target: &shadow_raster::target::Target,
        weights: EnergyWeights,
        hints: &[Hint],
    ) -> Result<Self, EnergyError> {
        let scene = ShadowScene::new(stage, shadow_raster::scene::ShadowRig::new(shadow_body)?)?;
        let cost_target = CostTarget::new(target, 2.0);
        cost_target.check_size(scene.width(), scene.height())?;
        let rest = skeleton::forward_kinematics(&body.skeleton, &body.rest_pose);
        let spheres = skeleton::spheres::fit_body_spheres(
            &body.skeleton,
            &rest,
            &body.positions,
            &body.dominant_joints(),
        )?;
        let space =
            PoseSpace::new(body, f64::from(stage.floor_height))?.with_contact_spheres(&spheres);
        let hints = hints
            .iter()
            .enumerate()
            .map(|(index, h)| {
                let joints = h
                    .joints
                    .iter()
                    .map(|n| {
                        body.skeleton.find(n).ok_or_else(|| EnergyError::HintJoint {
                            index,
                            joint: n.clone(),
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((h.point, joints))
            })
            .collect::<Result<Vec<_>, EnergyError>>()?;
        let rest_self_penetration = space.self_penetration(&spheres, &rest);
        Ok(Self {
            stage: stage.clone(),
            scene,
            target: cost_target,
            space,
            spheres,
            weights,
            hints,
            rest_self_penetration,
        })
    }

    /// The same stage, bodies and weights scoring another target (a frame of a sequence).
    pub fn with_target(&self, target: &shadow_raster::target::Target) -> Result<Self, EnergyError> {
        let cost_target = CostTarget::new(target, 2.0);
        cost_target.check_size(self.scene.width(), self.scene.height())?;
        Ok(Self {
            target: cost_target,
            ..self.clone()
        })
    }

    /// Scores candidates (each the concatenated coordinates of `actors` actors).
    pub fn evaluate(
        &self,
        backend: &mut dyn ShadowBackend,
        candidates: &[&[f64]],
        actors: usize,
        request: &EvalRequest,
    ) -> Result<Vec<Evaluation>, EnergyError> {
        let dims = self.space.dims();
        let placed: Vec<Vec<PlacedActor>> = {
            use rayon::prelude::*;
            candidates
                .par_iter()
                .map_init(ForwardKinematics::default, |fk, x| {
                    (0..actors)
                        .map(|a| {
                            self.space
                                .place(x.get(a * dims..(a + 1) * dims).unwrap_or(&[]), fk)
                        })
                        .collect()
                })
                .collect()
        };
        let mut batch = PoseBatch::new(&self.scene.rig, actors)?;
        let mut valid = Vec::with_capacity(placed.len());
        let parked = vec![
            RigidTransform::from_translation(DVec3::new(0.0, -10.0, 0.0));
            self.space.skeleton.len()
        ];
        for cand in &placed {
            let refs: Vec<&[RigidTransform]> =
                cand.iter().map(|a| a.world_from_joint.as_slice()).collect();
            let ok = batch.push(&self.scene.rig, &refs).is_ok();
            if !ok {
                // Out of the fixed-point range: render it parked under the floor.
                let parked_refs: Vec<&[RigidTransform]> = vec![parked.as_slice(); actors];
                batch.push(&self.scene.rig, &parked_refs)?;
            }
            valid.push(ok);
        }
        let raws = backend.evaluate(&self.scene, &batch, &self.target, request)?;
        Ok(placed
            .into_iter()
            .zip(raws)
            .zip(valid)
            .map(|((actors, raw), ok)| {
                let terms = self.terms(&actors, &raw);
                Evaluation {
                    energy: if ok {
                        terms.total(&self.weights)
                    } else {
                        INVALID_ENERGY
                    },
                    terms,
                    actors,
                    raw,
                }
            })
            .collect())
    }

    /// The unweighted terms of one actor alone (`world` = its body spheres).
    pub fn actor_terms(&self, a: &PlacedActor, world: &[Sphere]) -> ActorTerms {
        let w = &self.weights;
        let b = balance(&self.space, &self.spheres, a, world);
        let half = w.view_half_angle_degrees.to_radians();
        let visibility = a
            .world_from_joint
            .get(self.space.head)
            .and_then(|h| {
                visibility(
                    h.translation,
                    h.rotation * self.space.head_forward,
                    half,
                    self.stage.screen.center.as_dvec3(),
                    self.stage.screen.normal.as_dvec3(),
                )
            })
            .unwrap_or(1e6);
        ActorTerms {
            support_area: (w.min_support_area - b.support_area).max(0.0),
            com_margin: (w.min_com_margin - b.com_margin).max(0.0),
            com_margin_m: b.com_margin,
            self_penetration: (b.self_penetration - self.rest_self_penetration).max(0.0),
            visibility,
            dist_floor: a.floor_penetration,
            prop_penetration: self
                .stage
                .props
                .iter()
                .map(|p| {
                    box_penetration(
                        world,
                        p.center.as_dvec3(),
                        p.half_extents.as_dvec3(),
                        f64::from(p.yaw_degrees),
                    )
                })
                .sum(),
        }
    }

    fn terms(&self, actors: &[PlacedActor], raw: &RawEval) -> EnergyTerms {
        let shadow = ShadowTerms::new(raw, &self.target);
        let samples = self.target.samples.len().max(1) as f64;
        let area = f64::from(self.target.area.max(1));
        let union = f64::from(raw.union_area) + f64::from(self.target.area)
            - f64::from(raw.intersection_area);
        let w = &self.weights;
        let worlds: Vec<Vec<Sphere>> = actors
            .iter()
            .map(|a| self.spheres.world(&a.world_from_joint))
            .collect();
        let (mut support, mut margin, mut selfp, mut vis, mut props) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut floor = 0.0;
        let mut min_margin = f64::INFINITY;
        for (a, world) in actors.iter().zip(&worlds) {
            let t = self.actor_terms(a, world);
            support += t.support_area;
            margin += t.com_margin;
            min_margin = min_margin.min(t.com_margin_m);
            selfp += t.self_penetration;
            vis += t.visibility;
            props += t.prop_penetration;
            floor += t.dist_floor;
        }
        let hint = self
            .hints
            .iter()
            .map(|(point, joints)| {
                actors
                    .iter()
                    .flat_map(|a| joints.iter().filter_map(|&j| a.world_from_joint.get(j)))
                    .filter_map(|t| self.stage.project(t.translation.as_vec3()))
                    .map(|q| {
                        (f64::from(q.x) - point[0]).powi(2) + (f64::from(q.y) - point[1]).powi(2)
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .map(|d| if d.is_finite() { d } else { 1e6 })
            .sum();
        let share = w.min_presence * area / actors.len().max(1) as f64;
        let presence = if share > 0.0 {
            (0..actors.len())
                .map(|a| {
                    let own = raw.actor_area.get(a).copied().map_or(0.0, f64::from);
                    (1.0 - own / share).max(0.0)
                })
                .sum()
        } else {
            0.0
        };
        EnergyTerms {
            contour_position: shadow.contour_position / samples,
            contour_normal: shadow.contour_normal / samples,
            contour_curvature: shadow.contour_curvature / samples,
            coverage: f64::from(shadow.coverage()) / area,
            coherence: f64::from(shadow.coherence),
            visibility: vis,
            dist_floor: floor,
            support_area: support,
            com_margin: margin,
            penetration: actor_penetration(&worlds),
            prop_penetration: props,
            self_penetration: selfp,
            hint,
            presence,
            iou: if union > 0.0 {
                f64::from(raw.intersection_area) / union
            } else {
                0.0
            },
            min_com_margin: if min_margin.is_finite() {
                min_margin
            } else {
                0.0
            },
        }
    }
}

/// Per-actor balance figures of a solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActorReport {
    pub com_margin: f64,
    pub support_area: f64,
    pub self_penetration: f64,
    /// Largest sphere overlap (m) with any other actor or with the floor.
    pub max_penetration: f64,
    /// Depth (m) of the body below the floor.
    pub floor_penetration: f64,
}

impl Problem {
    pub fn actor_reports(&self, actors: &[PlacedActor]) -> Vec<ActorReport> {
        let worlds: Vec<Vec<Sphere>> = actors
            .iter()
            .map(|a| self.spheres.world(&a.world_from_joint))
            .collect();
        actors
            .iter()
            .zip(&worlds)
            .enumerate()
            .map(|(i, (a, world))| {
                let b = balance(&self.space, &self.spheres, a, world);
                let max_penetration = worlds
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .flat_map(|(_, other)| {
                        world.iter().flat_map(move |s| {
                            other.iter().map(move |o| {
                                (s.radius + o.radius - (s.center - o.center).length()).max(0.0)
                            })
                        })
                    })
                    .fold(a.floor_penetration, f64::max);
                ActorReport {
                    com_margin: b.com_margin,
                    support_area: b.support_area,
                    self_penetration: (b.self_penetration - self.rest_self_penetration).max(0.0),
                    max_penetration,
                    floor_penetration: a.floor_penetration,
                }
            })
            .collect()
    }
}
