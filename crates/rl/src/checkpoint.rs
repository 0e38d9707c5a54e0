//! Durable runs: the whole learner (networks, target networks, Adam state, replay memory, RNG
//! position, counters and curve) written atomically every N episodes; a resumed run continues
//! bit-identically to an uninterrupted one with the same seed.

use crate::curriculum::MissedTargets;
use crate::dql::{Learner, Strategy};
use crate::env::Env;
use crate::selection::{PolicyAverage, SelectedPolicy, SelectionRow, SelectionSettings};
use std::path::Path;

/// Version 12: the missed-target curriculum (`Learner::missed`).
/// Version 11: π's running average (`Learner::average`).
/// Version 10: model selection (`Learner::selection`, `selections`, `selected`).
/// Version 07: `Learner::iterations` (06 added `DqlOptions::cacla_advantage`, 05 `evo_hold`,
/// 04 `soft_target_tau`).
/// Postcard is not self-describing, so every layout change bumps the version and older files
/// are refused by their header.
const MAGIC: &[u8; 8] = b"CHRLCK12";

/// Checkpoint errors, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{file}: cannot read checkpoint: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: cannot write checkpoint: {source}")]
    Write {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not a choreo RL checkpoint (expected header {expected:?})")]
    Header { file: String, expected: String },
    #[error(
        "{file}: checkpoint format {found:?}, but this build reads {expected:?}: train the run again"
    )]
    Version {
        file: String,
        found: String,
        expected: String,
    },
    #[error("{file}: corrupt checkpoint at byte {offset}: {message}")]
    Decode {
        file: String,
        offset: usize,
        message: String,
    },
    #[error("learning failed: {0}")]
    Learn(#[from] crate::mlp::MlpError),
}

/// Encodes a learner (header + postcard).
pub fn encode(l: &Learner) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    if let Ok(body) = postcard::to_allocvec(l) {
        out.extend_from_slice(&body);
    }
    out
}

/// Writes `l` to `path` atomically.
pub fn save(path: &Path, l: &Learner) -> Result<(), CheckpointError> {
    skeleton::atomic::write_atomic(path, &encode(l)).map_err(|source| CheckpointError::Write {
        file: path.display().to_string(),
        source,
    })
}

/// Versions 09–11, which this build still reads: the layout without the trailing fields they
/// lacked (09: model selection, the average and the curriculum; 10: the last two; 11: the
/// curriculum).
const MAGIC_09: &[u8; 8] = b"CHRLCK09";
const MAGIC_10: &[u8; 8] = b"CHRLCK10";
const MAGIC_11: &[u8; 8] = b"CHRLCK11";

/// Postcard writes fields in order, so an older body followed by the encodings of the
/// trailing fields it lacks is the new layout.
fn upgraded(
    old: &[u8],
    tail: &impl serde::Serialize,
    file: &str,
) -> Result<Vec<u8>, CheckpointError> {
    let tail = postcard::to_allocvec(tail).map_err(|e| CheckpointError::Decode {
        file: file.into(),
        offset: old.len(),
        message: e.to_string(),
    })?;
    Ok([old, tail.as_slice()].concat())
}

/// Decodes bytes written by [`encode`], or by a version-09, -10 or -11 build (read as a run
/// without model selection, the average or the curriculum, as it lacked them); `file` names
/// the source in errors.
pub fn decode(bytes: &[u8], file: &str) -> Result<Learner, CheckpointError> {
    let upgraded_body;
    let body = if let Some(body) = bytes.strip_prefix(MAGIC.as_slice()) {
        body
    } else if let Some(old) = bytes.strip_prefix(MAGIC_11.as_slice()) {
        upgraded_body = upgraded(old, &MissedTargets::default(), file)?;
        upgraded_body.as_slice()
    } else if let Some(old) = bytes.strip_prefix(MAGIC_10.as_slice()) {
        let none: (PolicyAverage, MissedTargets) = Default::default();
        upgraded_body = upgraded(old, &none, file)?;
        upgraded_body.as_slice()
    } else if let Some(old) = bytes.strip_prefix(MAGIC_09.as_slice()) {
        let none: (
            SelectionSettings,
            Vec<SelectionRow>,
            Option<SelectedPolicy>,
            PolicyAverage,
            MissedTargets,
        ) = Default::default();
        upgraded_body = upgraded(old, &none, file)?;
        upgraded_body.as_slice()
    } else {
        let expected = String::from_utf8_lossy(MAGIC).into_owned();
        return Err(match bytes.get(..MAGIC.len()) {
            Some(h) if h.starts_with(b"CHRLCK") => CheckpointError::Version {
                file: file.into(),
                found: String::from_utf8_lossy(h).into_owned(),
                expected,
            },
            _ => CheckpointError::Header {
                file: file.into(),
                expected,
            },
        });
    };
    let l: Learner = postcard::from_bytes(body).map_err(|e| CheckpointError::Decode {
        file: file.into(),
        offset: MAGIC.len(),
        message: e.to_string(),
    })?;
    for (name, m) in [
        ("policy", &l.policy),
        ("q", &l.q),
        ("policy_target", &l.policy_target),
        ("q_target", &l.q_target),
    ] {
        m.validate().map_err(|message| CheckpointError::Decode {
            file: file.into(),
            offset: MAGIC.len(),
            message: format!("{name}: {message}"),
        })?;
    }
    for (name, m) in [("replay", &l.replay), ("successes", &l.successes)] {
        m.validate().map_err(|message| CheckpointError::Decode {
            file: file.into(),
            offset: MAGIC.len(),
            message: format!("{name}: {message}"),
        })?;
    }
    l.missed
        .validate()
        .map_err(|message| CheckpointError::Decode {
            file: file.into(),
            offset: MAGIC.len(),
            message,
        })?;
    let n = l.policy.params.len();
    let kept = l.selected.as_ref().map(|b| b.params.len());
    let average = Some(l.average.params.len()).filter(|&m| m > 0);
    for (name, m) in [("selected policy", kept), ("averaged policy", average)] {
        if let Some(m) = m.filter(|&m| m != n) {
            return Err(CheckpointError::Decode {
                file: file.into(),
                offset: MAGIC.len(),
                message: format!("{name}: {m} parameters, expected {n} (the policy's)"),
            });
        }
    }
    Ok(l)
}

/// Reads a checkpoint.
pub fn load(path: &Path) -> Result<Learner, CheckpointError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
        file: file.clone(),
        source,
    })?;
    decode(&bytes, &file)
}

/// Trains until the learner's budget or stop rule, `keep_going` says stop, or
/// `stop_after_episode` (a simulated kill, for tests). Checkpoints every `every` episodes
/// and at the end.
pub fn train(
    l: &mut Learner,
    env: &Env,
    path: Option<&Path>,
    every: u64,
    stop_after_episode: Option<u64>,
    mut on_episode: impl FnMut(&Learner, Strategy) -> bool,
) -> Result<(), CheckpointError> {
    while !l.done() {
        if stop_after_episode.is_some_and(|s| l.episode >= s) {
            return Ok(());
        }
        let s = l.iterate(env)?;
        if let Some(p) = path
            && every > 0
            && l.episode.is_multiple_of(every)
        {
            save(p, l)?;
        }
        if !on_episode(l, s) {
            break;
        }
    }
    if let Some(p) = path {
        save(p, l)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dql::{DqlOptions, Method};
    use crate::env::TaskKind;

    fn setup() -> (Env, Learner) {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.horizon = 8;
        let opts = DqlOptions {
            hidden: 16,
            batch: 8,
            updates_per_episode: 4,
            target_every: 3,
            evo_generations: 2,
            evo_popsize: 4,
            evo_keep: 1,
            eval_every: 4,
            eval_goals: 2,
            max_episodes: Some(12),
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoCacla, opts, 11).unwrap();
        l.selection = SelectionSettings {
            every: 3,
            goals: 2,
            symmetric: false,
        };
        l.average.window = 4;
        l.missed = MissedTargets::new(0.5, 4).unwrap();
        (env, l)
    }

    #[test]
    fn resume_after_a_kill_matches_an_uninterrupted_run() {
        let (env, mut a) = setup();
        train(&mut a, &env, None, 0, None, |_, _| true).unwrap();
        assert_eq!(a.episode, 12);
        assert!(
            a.contributions[2] > 0,
            "no evolutionary episode: {:?}",
            a.contributions
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.bin");
        let (_, mut b) = setup();
        // Killed after episode 6; the last checkpoint is from episode 5.
        train(&mut b, &env, Some(&path), 5, Some(6), |_, _| true).unwrap();
        drop(b);
        let mut c = load(&path).unwrap();
        assert_eq!(c.episode, 5);
        train(&mut c, &env, Some(&path), 5, None, |_, _| true).unwrap();
        assert_eq!(c.policy.params, a.policy.params);
        assert_eq!(c.q.params, a.q.params);
        assert_eq!(c.adam_q, a.adam_q);
        assert_eq!(c.replay, a.replay);
        assert_eq!(c.rng, a.rng);
        assert_eq!(c.curve, a.curve);
        // Four validations, each of π and of its average.
        assert_eq!(c.selections.len(), 8);
        assert_eq!(
            c.selections.iter().filter(|r| r.flown.averaged()).count(),
            4
        );
        assert_eq!(c.selected, a.selected);
        assert_eq!(c.average, a.average);
        assert_eq!(c.average.params.len(), c.policy.params.len());
        // The swimmer reaches no target, so the curriculum holds its last four.
        assert_eq!(c.missed, a.missed);
        assert_eq!(c.missed.len(), 4);
        assert_eq!(encode(&c), encode(&a));
        // Damaged files are reported, not loaded.
        let bytes = std::fs::read(&path).unwrap();
        assert!(decode(&bytes[..bytes.len() / 2], "half").is_err());
        assert!(matches!(
            decode(b"nonsense", "x"),
            Err(CheckpointError::Header { .. })
        ));
        // A file of an older layout is named as such.
        let mut old = bytes.clone();
        old[..8].copy_from_slice(b"CHRLCK03");
        let e = decode(&old, "old.bin").unwrap_err();
        assert!(matches!(e, CheckpointError::Version { .. }), "{e}");
        assert!(e.to_string().contains("\"CHRLCK03\"") && e.to_string().contains("old.bin"));
    }

    #[test]
    fn a_version_09_checkpoint_reads_as_a_run_without_model_selection() {
        let (env, mut a) = setup();
        a.selection = SelectionSettings::default();
        a.average = PolicyAverage::default();
        a.missed = MissedTargets::default();
        a.opts.max_episodes = Some(3);
        train(&mut a, &env, None, 0, None, |_, _| true).unwrap();
        let new = encode(&a);
        // What version 09 wrote: the same body without the trailing selection, average and
        // curriculum.
        let tail = postcard::to_allocvec(&(
            SelectionSettings::default(),
            0u8,
            0u8,
            0u8,
            0u8,
            MissedTargets::default(),
        ))
        .unwrap();
        assert_eq!(
            tail.len(),
            17,
            "every, goals, symmetric, no rows, no policy, no window, no average, \
             probability (8 bytes), capacity, no missed targets"
        );
        let body = new[MAGIC.len()..new.len() - tail.len()].to_vec();
        let old = [MAGIC_09.as_slice(), &body].concat();
        let b = decode(&old, "v09.bin").unwrap();
        assert_eq!(b.selection, SelectionSettings::default());
        assert!(b.selections.is_empty() && b.selected.is_none());
        assert_eq!(encode(&b), new);
        // Cut short, it is still reported as corrupt.
        assert!(matches!(
            decode(&old[..old.len() - 40], "v09.bin"),
            Err(CheckpointError::Decode { .. })
        ));
    }

    #[test]
    fn a_version_10_checkpoint_reads_as_a_run_without_an_average() {
        let (env, mut a) = setup();
        a.average = PolicyAverage::default();
        a.missed = MissedTargets::default();
        a.opts.max_episodes = Some(3);
        train(&mut a, &env, None, 0, None, |_, _| true).unwrap();
        assert!(!a.selections.is_empty() && a.selected.is_some());
        let new = encode(&a);
        // What version 10 wrote: the same body without the trailing average (window, weights)
        // and curriculum (probability, capacity, targets).
        let tail =
            postcard::to_allocvec(&(PolicyAverage::default(), MissedTargets::default())).unwrap();
        assert_eq!(tail, [0; 12]);
        let body = new[MAGIC.len()..new.len() - tail.len()].to_vec();
        let old = [MAGIC_10.as_slice(), &body].concat();
        let b = decode(&old, "v10.bin").unwrap();
        assert_eq!(b.selected, a.selected);
        assert_eq!(b.average, PolicyAverage::default());
        assert_eq!(encode(&b), new);
        // An average of the wrong size is refused, naming it.
        let mut bad = a.clone();
        bad.average = PolicyAverage {
            window: 4,
            params: vec![0.0; 3],
        };
        let e = decode(&encode(&bad), "bad.bin").unwrap_err();
        assert!(
            e.to_string().contains("averaged policy: 3 parameters"),
            "{e}"
        );
    }

    #[test]
    fn a_version_11_checkpoint_reads_as_a_run_without_the_curriculum() {
        let (env, mut a) = setup();
        a.missed = MissedTargets::default();
        a.opts.max_episodes = Some(3);
        train(&mut a, &env, None, 0, None, |_, _| true).unwrap();
        let new = encode(&a);
        let tail = postcard::to_allocvec(&MissedTargets::default()).unwrap();
        let body = new[MAGIC.len()..new.len() - tail.len()].to_vec();
        let old = [MAGIC_11.as_slice(), &body].concat();
        let b = decode(&old, "v11.bin").unwrap();
        assert_eq!(b.missed, MissedTargets::default());
        assert_eq!(encode(&b), new);
        // Kept targets beyond the capacity are refused, naming them.
        let mut bad = a.clone();
        bad.missed = MissedTargets::new(0.5, 2).unwrap();
        for x in [1.0, 2.0, 3.0] {
            bad.missed
                .record(&nalgebra::Vector3::new(x, 0.0, 0.0), false);
        }
        let mut bytes = encode(&bad);
        // The capacity is the byte before the two targets' count and their 48 bytes.
        let at = bytes.len() - 1 - 2 * 24 - 1;
        assert_eq!(bytes[at], 2);
        bytes[at] = 1;
        let e = decode(&bytes, "bad.bin").unwrap_err();
        assert!(
            e.to_string()
                .contains("2 missed targets kept, more than the capacity of 1"),
            "{e}"
        );
    }
}
