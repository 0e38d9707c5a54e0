//! Casting: the first cast of a principal-pose trial, chosen greedily from a library of
//! canonical poses rendered once as stamps at a grid of floor positions (not in the thesis,
//! whose trials all start from a row of T-poses, Fig. 3.5a, and rely on CMA-ES to move actors
//! across the stage). A cast is scored by the coverage energy of Eq. 3.3 plus each actor's own
//! physics energy (Eq. 3.6, visibility Eq. 3.5), actors never touching each other. The greedy
//! cast adds, actor by actor, the stamp that lowers that score most; the [`beam`] search keeps
//! the best partial casts of each size instead. Sweeps then re-cast each actor with the others
//! held until nothing changes.

mod beam;
pub mod library;
pub mod limbs;
pub mod stamp;
#[cfg(test)]
pub(crate) mod tests;

use std::time::Instant;

use rayon::prelude::*;
use shadow_raster::eval::{EvalRequest, ShadowBackend};
use shadow_raster::scene::PROP_BIT;
use skeleton::ForwardKinematics;
use skeleton::spheres::{Sphere, penetration_depth};

use crate::energy::{EnergyError, Evaluation, Problem};
use library::LibraryPose;
use stamp::{BitImage, Stamp};

/// Settings of [`StampSet::render`] and [`cast`].
#[derive(Clone, Debug, PartialEq)]
pub struct CastingOptions {
    /// Depth levels across the floor region.
    pub depths: usize,
    /// Spacing of the stamps' floor positions, as their shadows' shift on the screen (m).
    pub screen_spacing: f64,
    /// How far beyond the target's box (on the screen, m) stamps are still placed.
    pub margin: f64,
    /// Poses whose own physics energy exceeds this are left out of the library.
    pub max_solo_energy: f64,
    /// Largest summed sphere overlap (m) with an actor already cast.
    pub max_penetration: f64,
    /// Re-casting sweeps over the actors.
    pub sweeps: usize,
    /// A pose is kept only if its shadow's IoU with every kept pose's (same spot) is below this.
    pub distinct_iou: f64,
    /// Share of a solve's time budget the stamps may take.
    pub budget_share: f64,
    /// Width of the beam search over casts; 0 or 1 = the greedy cast alone.
    pub beam: usize,
}

impl Default for CastingOptions {
    fn default() -> Self {
        Self {
            depths: 4,
            screen_spacing: 0.2,
            margin: 0.3,
            max_solo_energy: 0.25,
            max_penetration: 0.01,
            sweeps: 4,
            distinct_iou: 0.85,
            budget_share: 0.3,
            beam: 16,
        }
    }
}

/// One library pose at one floor point, with its shadow and own physics energy.
#[derive(Clone, Debug)]
pub struct StampEntry {
    pub pose: usize,
    pub x: f64,
    pub z: f64,
    /// Weighted visibility, support, COM-margin, floor, prop and self-penetration terms.
    pub solo: f64,
    pub stamp: Stamp,
}

/// The library poses that stand balanced, rendered over the floor grid.
pub struct StampSet {
    pub poses: Vec<LibraryPose>,
    pub entries: Vec<StampEntry>,
    /// Shadow of the props (always part of the union).
    pub props: BitImage,
    /// Single-actor renders spent.
    pub evaluations: u64,
}

/// Candidates rendered per backend call.
const BATCH: usize = 64;

impl StampSet {
    /// Steadies `library` (see [`steady`]), keeps the poses that stand on their own and differ
    /// from each other, and renders them over the floor grid — a spread subset of them if the
    /// `deadline` comes first.
    pub fn render(
        problem: &Problem,
        backend: &mut dyn ShadowBackend,
        library: &[LibraryPose],
        opts: &CastingOptions,
        deadline: Option<Instant>,
    ) -> Result<Self, EnergyError> {
        let late = || deadline.is_some_and(|d| Instant::now() > d);
        let (w, h) = (
            problem.target.width as usize,
            problem.target.height as usize,
        );
        let (z0, z1) = crate::solver::floor_region(&problem.stage);
        let depths: Vec<f64> = (0..opts.depths.max(1))
            .map(|k| z0 + (z1 - z0) * (k as f64 + 0.5) / opts.depths.max(1) as f64)
            .collect();
        let mid = depths.get(depths.len() / 2).copied().unwrap_or(z0);
        let request = EvalRequest {
            images: true,
            shadows_only: true,
            ..EvalRequest::default()
        };
        let mut evaluations = 0;
        // Keep the poses that stand on their own (balance is the same at every floor point).
        let all: Vec<LibraryPose> = library
            .par_iter()
            .map_init(ForwardKinematics::default, |fk, p| {
                if late() {
                    p.clone()
                } else {
                    steady(problem, p, mid, fk)
                }
            })
            .collect();
        let mut poses = Vec::new();
        let mut kept = Vec::new();
        let mut props = BitImage::new(w, h);
        for chunk in all.chunks(BATCH) {
            if late() && !poses.is_empty() {
                break;
            }
            let xs: Vec<Vec<f64>> = chunk.iter().map(|p| p.params(0.0, mid)).collect();
            let refs: Vec<&[f64]> = xs.iter().map(Vec::as_slice).collect();
            let evals = problem.evaluate(backend, &refs, 1, &request)?;
            evaluations += evals.len() as u64;
            if let Some(e) = evals.first() {
                props = BitImage::from_fn(w, h, |k| {
                    e.raw.image.get(k).is_some_and(|m| m >> PROP_BIT & 1 != 0)
                });
            }
            for (p, e) in chunk.iter().zip(&evals) {
                if solo_energy(problem, e) <= opts.max_solo_energy {
                    let stamp = Stamp::from_mask_image(&e.raw.image, w, h, 0);
                    // Poses whose shadows nearly coincide with one kept already add nothing.
                    if stamp.area > 0
                        && kept
                            .iter()
                            .all(|k: &Stamp| k.iou(&stamp, w, h) < opts.distinct_iou)
                    {
                        poses.push(p.clone());
                        kept.push(stamp);
                    }
                }
            }
        }
        let extent = crate::solver::target_box(problem);
        let stage = &problem.stage;
        let (lx, lz, sz) = (
            f64::from(stage.light.x),
            f64::from(stage.light.z),
            f64::from(stage.screen.center.z),
        );
        let mut spots = Vec::new();
        for &z in &depths {
            let mag = (lz - sz) / (lz - z);
            let (a, b) = (extent.0 - opts.margin, extent.1 + opts.margin);
            let n = ((b - a) / opts.screen_spacing.max(1e-3)).ceil().max(1.0) as usize;
            for k in 0..=n {
                let screen_x = a + (b - a) * k as f64 / n as f64;
                let x = lx + (screen_x - lx) / mag;
                if (-1.6..=1.6).contains(&x) {
                    spots.push((x, z));
                }
            }
        }
        // Pose-major in a scattered pose order, so that a set cut short by the deadline still
        // holds whole poses of every kind at every spot.
        let n = poses.len();
        let stride = (1..)
            .map(|k| n / 3 + k)
            .find(|&s| gcd(s, n) == 1)
            .unwrap_or(1);
        let jobs: Vec<(usize, f64, f64)> = (0..n)
            .map(|k| (k * stride) % n.max(1))
            .flat_map(|p| spots.iter().map(move |&(x, z)| (p, x, z)))
            .collect();
        let mut entries = Vec::with_capacity(jobs.len());
        for chunk in jobs.chunks(BATCH) {
            if late() {
                break;
            }
            let xs: Vec<Vec<f64>> = chunk
                .iter()
                .map(|&(p, x, z)| poses.get(p).map_or_else(Vec::new, |q| q.params(x, z)))
                .collect();
            let refs: Vec<&[f64]> = xs.iter().map(Vec::as_slice).collect();
            let evals = problem.evaluate(backend, &refs, 1, &request)?;
            evaluations += evals.len() as u64;
            for (&(pose, x, z), e) in chunk.iter().zip(evals) {
                let stamp = Stamp::from_mask_image(&e.raw.image, w, h, 0);
                let solo = solo_energy(problem, &e);
                if stamp.area > 0 && solo <= opts.max_solo_energy {
                    entries.push(StampEntry {
                        pose,
                        x,
                        z,
                        solo,
                        stamp,
                    });
                }
            }
        }
        Ok(Self {
            poses,
            entries,
            props,
            evaluations,
        })
    }

    fn params(&self, entry: usize) -> Vec<f64> {
        self.entries
            .get(entry)
            .and_then(|e| self.poses.get(e.pose).map(|p| p.params(e.x, e.z)))
            .unwrap_or_default()
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The own physics energy of a one-actor evaluation.
fn solo_energy(problem: &Problem, e: &crate::energy::Evaluation) -> f64 {
    e.actors.first().map_or(f64::INFINITY, |a| {
        let world = problem.spheres.world(&a.world_from_joint);
        problem.actor_terms(a, &world).weighted(&problem.weights)
    })
}

/// Joints whose x (flex) and z (side) coordinates [`steady`] may move: the hips and the lower
/// back shift the body over its support.
const STEADYING: [&str; 3] = ["LeftUpLeg", "RightUpLeg", "LowerBack"];

/// Steadies a library pose: a compass search over the [`STEADYING`] coordinates for the least
/// own physics energy (balance, support, self-penetration, visibility), pulled gently toward
/// the pose as designed.
pub fn steady(
    problem: &Problem,
    pose: &LibraryPose,
    z: f64,
    fk: &mut ForwardKinematics,
) -> LibraryPose {
    let coords: Vec<usize> = STEADYING
        .iter()
        .filter_map(|n| crate::actor::FREE_JOINTS.iter().position(|f| f == n))
        .flat_map(|k| [3 * k, 3 * k + 2])
        .collect();
    let w = &problem.weights;
    let energy = |joints: &[f64], fk: &mut ForwardKinematics| {
        let mut x = vec![0.0, z, pose.yaw];
        x.extend_from_slice(joints);
        let a = problem.space.place(&x, fk);
        let world = problem.spheres.world(&a.world_from_joint);
        let pull: f64 = joints
            .iter()
            .zip(&pose.joints)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        problem.actor_terms(&a, &world).weighted(w) + 0.05 * pull
    };
    let mut best = pose.joints.clone();
    let mut f = energy(&best, fk);
    let mut step = 0.15;
    let mut evaluations = 0;
    while step > 0.02 && f > 1e-3 && evaluations < 150 {
        let mut improved = false;
        for &c in &coords {
            for sign in [1.0, -1.0] {
                let mut trial = best.clone();
                if let Some(v) = trial.get_mut(c) {
                    *v += sign * step;
                }
                let g = energy(&trial, fk);
                evaluations += 1;
                if g < f {
                    (best, f, improved) = (trial, g, true);
                    break;
                }
            }
        }
        if !improved {
            step /= 2.0;
        }
    }
    LibraryPose {
        joints: best,
        ..pose.clone()
    }
}

/// A cast: the chosen stamps (indices into the [`StampSet`]), their coordinates and the IoU
/// of their union.
#[derive(Clone, Debug)]
pub struct Cast {
    pub entries: Vec<usize>,
    pub params: Vec<f64>,
    pub names: Vec<String>,
    pub iou: f64,
    /// Σ own physics + weighted coverage relative to the empty stage (lower is better).
    pub score: f64,
}

/// What the stamps are scored against.
struct Scoring<'a> {
    set: &'a StampSet,
    problem: &'a Problem,
    target: BitImage,
    outside: BitImage,
    opts: &'a CastingOptions,
}

impl Scoring<'_> {
    /// Energy change of adding each stamp to `union` (Eq. 3.3 coverage, weighted, plus the
    /// stamp's own physics).
    fn scores(&self, union: &BitImage) -> Vec<(usize, f64)> {
        let uncovered = self.uncovered(union);
        let mut s: Vec<(usize, f64)> = self
            .set
            .entries
            .par_iter()
            .enumerate()
            .map(|(k, e)| (k, self.stamp_score(&uncovered, e)))
            .collect();
        s.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        s
    }

    /// [`Self::scores`] of one stamp.
    fn score(&self, entry: usize, union: &BitImage) -> f64 {
        self.set.entries.get(entry).map_or(f64::INFINITY, |e| {
            self.stamp_score(&self.uncovered(union), e)
        })
    }

    /// Target pixels and background pixels `union` leaves uncovered.
    fn uncovered(&self, union: &BitImage) -> (BitImage, BitImage) {
        (self.target.minus(union), self.outside.minus(union))
    }

    fn stamp_score(&self, (pos, neg): &(BitImage, BitImage), e: &StampEntry) -> f64 {
        let w = self.problem.weights.coverage / f64::from(self.problem.target.area.max(1));
        let gain = f64::from(pos.overlap(&e.stamp)) - f64::from(neg.overlap(&e.stamp));
        e.solo - w * gain
    }

    fn spheres(&self, entry: usize, fk: &mut ForwardKinematics) -> Vec<Sphere> {
        let placed = self.problem.space.place(&self.set.params(entry), fk);
        self.problem.spheres.world(&placed.world_from_joint)
    }

    /// The best-scoring stamp that does not run into `others` (entries with their spheres; an
    /// entry outside the set is always checked), skipping the first `skip` admissible ones.
    fn best(
        &self,
        union: &BitImage,
        others: &[(usize, Vec<Sphere>)],
        skip: usize,
        fk: &mut ForwardKinematics,
    ) -> Option<(usize, f64)> {
        self.admissible(union, others, skip + 1, fk)
            .into_iter()
            .nth(skip)
    }

    /// The `count` best-scoring stamps that do not run into `others` (see [`Self::best`]),
    /// best first.
    fn admissible(
        &self,
        union: &BitImage,
        others: &[(usize, Vec<Sphere>)],
        count: usize,
        fk: &mut ForwardKinematics,
    ) -> Vec<(usize, f64)> {
        let mut found = Vec::with_capacity(count);
        if count == 0 {
            return found;
        }
        for (k, score) in self.scores(union) {
            let Some(e) = self.set.entries.get(k) else {
                continue;
            };
            let near = others.iter().any(|(o, _)| {
                self.set
                    .entries
                    .get(*o)
                    .is_none_or(|f| (f.x - e.x).hypot(f.z - e.z) < 2.0)
            });
            if near {
                let mine = self.spheres(k, fk);
                let hit = others
                    .iter()
                    .any(|(_, s)| penetration_depth(&mine, s) > self.opts.max_penetration);
                if hit {
                    continue;
                }
            }
            found.push((k, score));
            if found.len() == count {
                break;
            }
        }
        found
    }

    fn union_of(&self, entries: impl Iterator<Item = usize>) -> BitImage {
        let mut u = self.set.props.clone();
        for k in entries {
            if let Some(e) = self.set.entries.get(k) {
                u.add(&e.stamp);
            }
        }
        u
    }
}

impl<'a> Scoring<'a> {
    fn new(problem: &'a Problem, set: &'a StampSet, opts: &'a CastingOptions) -> Self {
        let (w, h) = (
            problem.target.width as usize,
            problem.target.height as usize,
        );
        let bits = &problem.target.bits;
        Self {
            set,
            problem,
            target: BitImage::from_fn(w, h, |k| bits.get(k).is_some_and(|&b| b != 0)),
            outside: BitImage::from_fn(w, h, |k| bits.get(k).is_none_or(|&b| b == 0)),
            opts,
        }
    }

    /// The score of a cast (Σ own physics + weighted coverage, relative to the props alone):
    /// what the greedy and the beam choices add up stamp by stamp.
    fn cast_score(&self, entries: &[usize]) -> f64 {
        let w = self.problem.weights.coverage / f64::from(self.problem.target.area.max(1));
        let gain = |u: &BitImage| {
            f64::from(self.target.count() - self.target.minus(u).count())
                - f64::from(self.outside.count() - self.outside.minus(u).count())
        };
        let solo: f64 = entries
            .iter()
            .filter_map(|&k| self.set.entries.get(k))
            .map(|e| e.solo)
            .sum();
        let union = self.union_of(entries.iter().copied());
        solo - w * (gain(&union) - gain(&self.set.props))
    }

    fn iou(&self, union: &BitImage) -> f64 {
        let target = self.target.count();
        let inter = f64::from(target - self.target.minus(union).count());
        let uni = f64::from(union.count()) + f64::from(target) - inter;
        if uni > 0.0 { inter / uni } else { 0.0 }
    }
}

/// Casts `actors` actors (fewer only where every stamp would run into the cast). `variant` > 0
/// takes the `variant`-th best cast instead of the best, for diverse trials: with a beam
/// ([`CastingOptions::beam`] > 1) the `variant`-th cheapest of [`casts`], else the greedy cast
/// from the `variant`-th best first actor.
pub fn cast(
    problem: &Problem,
    set: &StampSet,
    actors: usize,
    variant: usize,
    opts: &CastingOptions,
) -> Cast {
    if opts.beam > 1 {
        let mut all = casts(problem, set, actors, actors, variant + 1, opts);
        if let Some(c) = all.pop().and_then(|mut v| {
            let k = variant.min(v.len().saturating_sub(1));
            (k < v.len()).then(|| v.swap_remove(k))
        }) {
            return c;
        }
    }
    greedy(problem, set, actors, variant, opts)
}

/// The greedy cast: each actor in turn takes the best stamp for what the others leave
/// (`variant` skips that many first actors), then [`sweep`]s.
pub fn greedy(
    problem: &Problem,
    set: &StampSet,
    actors: usize,
    variant: usize,
    opts: &CastingOptions,
) -> Cast {
    let scoring = Scoring::new(problem, set, opts);
    let mut fk = ForwardKinematics::default();
    let mut chosen: Vec<(usize, Vec<Sphere>)> = Vec::new();
    for step in 0..actors {
        let union = scoring.union_of(chosen.iter().map(|c| c.0));
        let skip = if step == 0 { variant } else { 0 };
        let Some((k, _)) = scoring.best(&union, &chosen, skip, &mut fk) else {
            break;
        };
        let s = scoring.spheres(k, &mut fk);
        chosen.push((k, s));
    }
    sweep(&scoring, &mut chosen, &mut fk);
    finish(&scoring, chosen.iter().map(|c| c.0).collect())
}

/// The best casts of `lo..=hi` actors: entry `n − lo` holds up to `variants` distinct casts of
/// `n` actors, cheapest (by [`Scoring::cast_score`]) first. Candidates are the beam's
/// finalists ([`beam::beam`], width [`CastingOptions::beam`]) and the greedy cast, each
/// [`sweep`]t; the greedy one is among them, so the first is never worse than it.
pub fn casts(
    problem: &Problem,
    set: &StampSet,
    lo: usize,
    hi: usize,
    variants: usize,
    opts: &CastingOptions,
) -> Vec<Vec<Cast>> {
    let scoring = Scoring::new(problem, set, opts);
    let mut fk = ForwardKinematics::default();
    let levels = beam::beam(&scoring, hi, opts.beam.max(1), &mut fk);
    (lo.max(1)..=hi)
        .map(|n| {
            let mut found: Vec<(f64, Vec<usize>)> = Vec::new();
            let mut add = |entries: Vec<usize>| {
                let mut key = entries.clone();
                key.sort_unstable();
                if entries.len() == n
                    && !found.iter().any(|(_, f)| {
                        let mut g = f.clone();
                        g.sort_unstable();
                        g == key
                    })
                {
                    found.push((scoring.cast_score(&entries), entries));
                }
            };
            let finalists = levels.get(n - 1).map_or(&[][..], Vec::as_slice);
            for (entries, _) in finalists.iter().take(variants.max(4)) {
                let mut chosen: Vec<(usize, Vec<Sphere>)> = entries
                    .iter()
                    .map(|&k| (k, scoring.spheres(k, &mut fk)))
                    .collect();
                sweep(&scoring, &mut chosen, &mut fk);
                add(chosen.into_iter().map(|c| c.0).collect());
            }
            add(greedy(problem, set, n, 0, opts).entries);
            found.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
            found
                .into_iter()
                .take(variants.max(1))
                .map(|(_, entries)| finish(&scoring, entries))
                .collect()
        })
        .collect()
}

/// Re-casts each actor with the others held until a sweep changes nothing (at most
/// [`CastingOptions::sweeps`]).
fn sweep(scoring: &Scoring<'_>, chosen: &mut [(usize, Vec<Sphere>)], fk: &mut ForwardKinematics) {
    for _ in 0..scoring.opts.sweeps {
        let mut changed = false;
        for i in 0..chosen.len() {
            let others: Vec<(usize, Vec<Sphere>)> = chosen
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, c)| c.clone())
                .collect();
            let union = scoring.union_of(others.iter().map(|c| c.0));
            let Some(current) = chosen.get(i).map(|c| c.0) else {
                continue;
            };
            let current_score = scoring.score(current, &union);
            if let Some((k, score)) = scoring.best(&union, &others, 0, fk)
                && score < current_score - 1e-9
            {
                let s = scoring.spheres(k, fk);
                if let Some(slot) = chosen.get_mut(i) {
                    *slot = (k, s);
                }
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

fn finish(scoring: &Scoring<'_>, entries: Vec<usize>) -> Cast {
    let set = scoring.set;
    let union = scoring.union_of(entries.iter().copied());
    Cast {
        params: entries.iter().flat_map(|&k| set.params(k)).collect(),
        names: entries
            .iter()
            .filter_map(|&k| set.entries.get(k))
            .filter_map(|e| set.poses.get(e.pose).map(|p| p.name.clone()))
            .collect(),
        iou: scoring.iou(&union),
        score: scoring.cast_score(&entries),
        entries,
    }
}

/// The best stamp to join the cast of `eval` (its rendered shadows and placed actors), if one
/// would lower the energy: the coordinates of the newcomer.
pub fn newcomer(
    problem: &Problem,
    set: &StampSet,
    eval: &Evaluation,
    opts: &CastingOptions,
) -> Option<Vec<f64>> {
    let scoring = Scoring::new(problem, set, opts);
    let (w, h) = (
        problem.target.width as usize,
        problem.target.height as usize,
    );
    let union = BitImage::from_fn(w, h, |k| eval.raw.image.get(k).is_some_and(|&m| m != 0));
    let cast: Vec<Sphere> = eval
        .actors
        .iter()
        .flat_map(|a| problem.spheres.world(&a.world_from_joint))
        .collect();
    let mut fk = ForwardKinematics::default();
    scoring
        .best(&union, &[(usize::MAX, cast)], 0, &mut fk)
        .filter(|(_, score)| *score < 0.0)
        .map(|(k, _)| set.params(k))
}
