//! Writing a refinement back into a candidate scene (thesis §4.5): the event clips of one event
//! node and the connecting paths to the neighbouring event clips are replaced in each
//! character's frame sequence, the changed characters keep their rigid placement up to the
//! edit, and the interaction constraints are met again by the Laplacian path edit and the time
//! warp, as scene generation does. The result plays like any generated scene (`scene export`).

use crate::{RankError, Result};
use motion_graph::Ground2;
use motion_graph::db::MotionDb;
use motion_graph::editing::{EditOptions, Interaction, edit_paths, time_warp};
use motion_graph::labels::Segment;
use motion_graph::paths::PathTable;
use motion_graph::scene::{CandidateScene, CharacterTrack, Piece, PieceKind, SceneConstraint};

/// A character's new clip at the event and the connecting paths to its neighbouring event
/// clips: indices into the path-table entries previous → new and new → next, `None` where the
/// character has no neighbouring event clip on that side.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipSwap {
    pub character: usize,
    pub segment: String,
    pub incoming: Option<usize>,
    pub outgoing: Option<usize>,
}

/// The new interaction constraint of a two-character event.
#[derive(Clone, Debug, PartialEq)]
pub struct NewInteraction {
    /// Responder's heading frame seen from the attacker's at the interaction frames.
    pub t_ar: Ground2,
    pub active_joint: String,
    pub responsive_joint: String,
}

/// What changes at one event node.
#[derive(Clone, Debug, PartialEq)]
pub struct EventSwap {
    pub event: usize,
    pub clips: Vec<ClipSwap>,
    /// Required for an event with an interaction constraint.
    pub interaction: Option<NewInteraction>,
}

/// Piece indices of a character's event clip at `event` and of the event clips just before and
/// after it in the character's sequence (`None` at the sequence ends or where the neighbouring
/// event is a pseudo idle node, which no connecting path reaches).
pub fn neighbour_pieces(
    track: &CharacterTrack,
    event: usize,
) -> Option<(Option<usize>, usize, Option<usize>)> {
    let clip_piece = |e: usize| {
        track.pieces.iter().position(
            |p| matches!(&p.kind, PieceKind::EventClip { event, .. } if *event == e && p.len > 0),
        )
    };
    let cur = clip_piece(event)?;
    let pos = track
        .event_frames
        .iter()
        .position(|&(e, _)| e as usize == event)?;
    let prev = pos
        .checked_sub(1)
        .and_then(|k| track.event_frames.get(k))
        .and_then(|&(e, _)| clip_piece(e as usize));
    let next = track
        .event_frames
        .get(pos + 1)
        .and_then(|&(e, _)| clip_piece(e as usize));
    Some((prev, cur, next))
}

fn invalid(what: String, why: String) -> RankError {
    RankError::Invalid { what, why }
}

/// One character's rebuilt frame sequence.
struct Rebuilt {
    nodes: Vec<u32>,
    pieces: Vec<Piece>,
    /// (old start, length, new start) of every piece kept as it was.
    kept: Vec<(usize, usize, usize)>,
    /// New node index of the new clip's key frame.
    key: usize,
}

impl Rebuilt {
    fn map(&self, old: usize) -> Option<usize> {
        self.kept
            .iter()
            .find(|(s, l, _)| old >= *s && old < s + l)
            .map(|(s, _, n)| n + old - s)
    }
}

fn segment<'a>(segments: &'a [Segment], name: &str) -> Result<&'a Segment> {
    segments.iter().find(|s| s.name == name).ok_or_else(|| {
        invalid(
            format!("event clip '{name}'"),
            "is not in the labels".into(),
        )
    })
}

fn piece_segment(p: &Piece) -> Option<&str> {
    match &p.kind {
        PieceKind::EventClip { segment, .. } => Some(segment),
        _ => None,
    }
}

/// The interior frames of path `index` from clip `from` to clip `to`, starting at global frame
/// `start` (the last frame of `from`) and arriving at `arrive` (the first frame of `to`).
fn path_frames(
    paths: &PathTable,
    from: &str,
    to: &str,
    index: usize,
    start: usize,
    arrive: usize,
) -> Result<Vec<u32>> {
    let idx = |n: &str| paths.events.iter().position(|e| e == n);
    let what = || format!("connecting path {index} from '{from}' to '{to}'");
    let (Some(f), Some(t)) = (idx(from), idx(to)) else {
        return Err(invalid(
            what(),
            "an event clip is not in the path table".into(),
        ));
    };
    let path = paths
        .get(f, t)
        .and_then(|e| e.paths.get(index))
        .ok_or_else(|| invalid(what(), "is not in the path table".into()))?;
    let nodes = path.nodes(start);
    if nodes.last() != Some(&arrive) {
        return Err(invalid(
            what(),
            format!("ends at frame {:?}, expected {arrive}", nodes.last()),
        ));
    }
    Ok(nodes
        .get(1..nodes.len().saturating_sub(1))
        .unwrap_or(&[])
        .iter()
        .map(|&n| n as u32)
        .collect())
}

fn rebuild(
    db: &MotionDb,
    segments: &[Segment],
    paths: &PathTable,
    track: &CharacterTrack,
    swap: &ClipSwap,
    event: usize,
    interaction: bool,
) -> Result<Rebuilt> {
    let who = format!("character {} at event {event}", track.name);
    let (prev, cur, next) = neighbour_pieces(track, event)
        .ok_or_else(|| invalid(who.clone(), "plays no event clip there".into()))?;
    let seg = segment(segments, &swap.segment)?;
    let (first, last) = (
        db.global(seg.clip, seg.first),
        db.global(seg.clip, seg.last),
    );
    if last < first || last >= db.total_frames() {
        return Err(invalid(
            format!("event clip '{}'", seg.name),
            "frames are outside the database".into(),
        ));
    }
    let key_local = match seg.interaction {
        Some(k) if interaction && k >= seg.first && k <= seg.last => k - seg.first,
        _ => 0,
    };
    let node_at = |i: usize| -> Result<usize> {
        track
            .nodes
            .get(i)
            .map(|&n| n as usize)
            .ok_or_else(|| invalid(who.clone(), format!("node {i} is outside the track")))
    };
    // Region of pieces rebuilt: from after the previous event clip to before the next one.
    let lo = prev.map_or(cur, |p| p + 1);
    let hi = next.unwrap_or(cur + 1);
    let mut out = Rebuilt {
        nodes: Vec::with_capacity(track.nodes.len()),
        pieces: Vec::with_capacity(track.pieces.len() + 2),
        kept: Vec::new(),
        key: 0,
    };
    let keep = |out: &mut Rebuilt, p: &Piece| -> Result<()> {
        let (s, l) = (p.start as usize, p.len as usize);
        let frames = track
            .nodes
            .get(s..s + l)
            .ok_or_else(|| invalid(who.clone(), format!("piece at node {s} is outside")))?;
        let start = out.nodes.len();
        out.kept.push((s, l, start));
        out.nodes.extend_from_slice(frames);
        out.pieces.push(Piece {
            kind: p.kind.clone(),
            start: start as u32,
            len: l as u32,
        });
        Ok(())
    };
    let push_path = |out: &mut Rebuilt, from: &str, to: &str, frames: Vec<u32>, index: usize| {
        if frames.is_empty() {
            return;
        }
        out.pieces.push(Piece {
            kind: PieceKind::ConnectingPath {
                from: from.to_string(),
                to: to.to_string(),
                path: index as u32,
            },
            start: out.nodes.len() as u32,
            len: frames.len() as u32,
        });
        out.nodes.extend(frames);
    };
    let idles = |a: usize, b: usize| {
        track
            .pieces
            .get(a..b)
            .unwrap_or(&[])
            .iter()
            .filter(|p| matches!(p.kind, PieceKind::Idle))
            .cloned()
            .collect::<Vec<_>>()
    };
    for p in track.pieces.get(..lo).unwrap_or(&[]) {
        keep(&mut out, p)?;
    }
    match (prev, swap.incoming) {
        (Some(pp), Some(k)) => {
            let pp_piece = &track.pieces[pp];
            let from = piece_segment(pp_piece).unwrap_or_default();
            let start = node_at((pp_piece.start + pp_piece.len) as usize - 1)?;
            let frames = path_frames(paths, from, &seg.name, k, start, first)?;
            push_path(&mut out, from, &seg.name, frames, k);
            for p in idles(pp + 1, cur) {
                keep(&mut out, &p)?;
            }
        }
        (None, None) => {}
        (Some(_), None) => {
            return Err(invalid(
                who.clone(),
                "needs an incoming connecting path from the previous event clip".into(),
            ));
        }
        (None, Some(_)) => {
            return Err(invalid(
                who.clone(),
                "has no previous event clip to connect from".into(),
            ));
        }
    }
    out.key = out.nodes.len() + key_local;
    out.pieces.push(Piece {
        kind: PieceKind::EventClip {
            event,
            segment: seg.name.clone(),
        },
        start: out.nodes.len() as u32,
        len: (last + 1 - first) as u32,
    });
    out.nodes.extend((first..=last).map(|f| f as u32));
    match (next, swap.outgoing) {
        (Some(np), Some(k)) => {
            let np_piece = &track.pieces[np];
            let to = piece_segment(np_piece).unwrap_or_default();
            let arrive = node_at(np_piece.start as usize)?;
            let frames = path_frames(paths, &seg.name, to, k, last, arrive)?;
            push_path(&mut out, &seg.name, to, frames, k);
            for p in idles(cur + 1, np) {
                keep(&mut out, &p)?;
            }
        }
        (None, None) => {}
        (Some(_), None) => {
            return Err(invalid(
                who.clone(),
                "needs an outgoing connecting path to the next event clip".into(),
            ));
        }
        (None, Some(_)) => {
            return Err(invalid(
                who.clone(),
                "has no next event clip to connect to".into(),
            ));
        }
    }
    for p in track.pieces.get(hi..).unwrap_or(&[]) {
        keep(&mut out, p)?;
    }
    Ok(out)
}

/// Effector-to-target distance of every interaction constraint on the scene's output (m).
pub fn contact_distances(db: &MotionDb, scene: &CandidateScene) -> Result<Vec<f64>> {
    motion_graph::generate::contact_distances(db, scene)
        .map_err(|e| invalid(format!("scene {}", scene.index), e.to_string()))
}

/// The scene with `swap` applied: frame sequences rebuilt, the changed characters placed
/// rigidly from their first unchanged frame, every interaction constraint re-solved by the
/// path edit and the time warp, energies, residuals and contact distances recomputed.
pub fn apply(
    db: &MotionDb,
    segments: &[Segment],
    paths: &PathTable,
    scene: &CandidateScene,
    swap: &EventSwap,
    opts: &EditOptions,
) -> Result<CandidateScene> {
    let e = swap.event;
    let constraint = scene.constraints.iter().position(|k| k.event == e);
    if constraint.is_some() && swap.interaction.is_none() {
        return Err(invalid(
            format!("event {e}"),
            "is an interaction: the swap needs its new constraint".into(),
        ));
    }
    let h = 1.0 / db.fps;
    let mut rebuilt: Vec<Option<Rebuilt>> = (0..scene.characters.len()).map(|_| None).collect();
    for s in &swap.clips {
        let track = scene
            .characters
            .get(s.character)
            .ok_or_else(|| invalid("swap".into(), format!("no character {}", s.character)))?;
        let r = rebuild(db, segments, paths, track, s, e, constraint.is_some())?;
        if let Some(slot) = rebuilt.get_mut(s.character) {
            *slot = Some(r);
        }
    }
    let mut tracks = scene.characters.clone();
    let mut times = Vec::with_capacity(tracks.len());
    for (c, track) in tracks.iter_mut().enumerate() {
        let Some(r) = &rebuilt[c] else {
            let t0 = track.times.first().copied().unwrap_or(0.0);
            times.push((0..track.nodes.len()).map(|k| t0 + k as f64 * h).collect());
            continue;
        };
        let nodes: Vec<usize> = r.nodes.iter().map(|&n| n as usize).collect();
        let local = motion_graph::synth::headings(db, &nodes);
        // Anchor: the first frame of the first piece kept as it was (else the first frame).
        let (old_a, new_a) = r.kept.first().map_or((0, 0), |&(s, _, n)| (s, n));
        let (Some(old_world), Some(new_local), Some(&old_t)) = (
            track.original_path.get(old_a),
            local.get(new_a),
            track.times.get(old_a),
        ) else {
            return Err(invalid(
                format!("character {}", track.name),
                "empty path".into(),
            ));
        };
        let world_from_local = old_world.compose(&new_local.inverse());
        track.original_path = local.iter().map(|l| world_from_local.compose(l)).collect();
        times.push(
            (0..nodes.len())
                .map(|k| old_t + (k as f64 - new_a as f64) * h)
                .collect::<Vec<f64>>(),
        );
        let mut frames = Vec::with_capacity(track.event_frames.len());
        for &(ev, node) in &track.event_frames {
            let new = if ev as usize == e {
                Some(r.key)
            } else {
                r.map(node as usize)
            };
            let new = new.ok_or_else(|| {
                invalid(
                    format!("character {}", track.name),
                    format!("event {ev}'s key frame {node} was replaced"),
                )
            })?;
            frames.push((ev, new as u32));
        }
        track.event_frames = frames;
        track.nodes.clone_from(&r.nodes);
        track.pieces.clone_from(&r.pieces);
    }
    let mut constraints = scene.constraints.clone();
    for (i, k) in constraints.iter_mut().enumerate() {
        let map = |c: usize, old: u32| -> Result<u32> {
            match rebuilt.get(c).and_then(Option::as_ref) {
                None => Ok(old),
                Some(r) if Some(i) == constraint => Ok(r.key as u32),
                Some(r) => r.map(old as usize).map(|x| x as u32).ok_or_else(|| {
                    invalid(
                        format!("constraint of event {}", k.event),
                        format!("frame {old} of character {c} was replaced"),
                    )
                }),
            }
        };
        k.active_frame = map(k.active, k.active_frame)?;
        k.responsive_frame = map(k.responsive, k.responsive_frame)?;
        if Some(i) == constraint
            && let Some(n) = &swap.interaction
        {
            k.t_ar = n.t_ar;
            k.active_joint.clone_from(&n.active_joint);
            k.responsive_joint.clone_from(&n.responsive_joint);
        }
    }
    let interactions: Vec<Interaction> = constraints
        .iter()
        .map(SceneConstraint::interaction)
        .collect();
    let original: Vec<Vec<Ground2>> = tracks.iter().map(|t| t.original_path.clone()).collect();
    let what = || format!("scene {} after the swap at event {e}", scene.index);
    let edit = edit_paths(&original, &interactions, &[], opts)
        .map_err(|err| invalid(what(), err.to_string()))?;
    let warp =
        time_warp(&times, &interactions, opts).map_err(|err| invalid(what(), err.to_string()))?;
    for (c, t) in tracks.iter_mut().enumerate() {
        if let (Some(p), Some(w)) = (edit.paths.get(c), warp.times.get(c)) {
            t.root_path.clone_from(p);
            t.times.clone_from(w);
        }
    }
    let mut out = scene.clone();
    out.characters = tracks;
    out.constraints = constraints;
    out.energies.spatial = edit.energy;
    out.energies.temporal = warp.energy;
    out.energies.max_displacement = edit.max_displacement;
    out.energies.warp_rate = warp.rate;
    out.residuals.position = edit.position_residual;
    out.residuals.angle = edit.angle_residual;
    out.residuals.time = warp.residual;
    let (a, b) = out.time_span();
    out.duration = b - a;
    out.residuals.contact = contact_distances(db, &out)?;
    Ok(out)
}
