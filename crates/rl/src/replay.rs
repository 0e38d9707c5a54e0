//! Experience tuples (s, a, r, s′) and the replay memory of Alg. 7 (a ring buffer).

use rand::Rng;
use serde::{Deserialize, Serialize};

/// One experience tuple. `done` marks a terminal s′ (no bootstrap).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub s: Vec<f32>,
    pub a: Vec<f32>,
    pub r: f32,
    pub s2: Vec<f32>,
    pub done: bool,
}

/// Fixed-capacity ring buffer of transitions, stored flat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayMemory {
    pub state_dim: usize,
    pub action_dim: usize,
    pub capacity: usize,
    len: usize,
    head: usize,
    s: Vec<f32>,
    a: Vec<f32>,
    r: Vec<f32>,
    s2: Vec<f32>,
    done: Vec<bool>,
}

/// A sampled minibatch (row-major).
#[derive(Debug, Clone, Default)]
pub struct Batch {
    pub s: Vec<f32>,
    pub a: Vec<f32>,
    pub r: Vec<f32>,
    pub s2: Vec<f32>,
    pub done: Vec<bool>,
    pub len: usize,
}

impl ReplayMemory {
    pub fn new(state_dim: usize, action_dim: usize, capacity: usize) -> ReplayMemory {
        let capacity = capacity.max(1);
        ReplayMemory {
            state_dim,
            action_dim,
            capacity,
            len: 0,
            head: 0,
            s: vec![0.0; capacity * state_dim],
            a: vec![0.0; capacity * action_dim],
            r: vec![0.0; capacity],
            s2: vec![0.0; capacity * state_dim],
            done: vec![false; capacity],
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds a transition, overwriting the oldest when full. Tuples of the wrong size are
    /// rejected (returns false).
    pub fn push(&mut self, t: &Transition) -> bool {
        let (ns, na) = (self.state_dim, self.action_dim);
        if t.s.len() != ns || t.s2.len() != ns || t.a.len() != na {
            return false;
        }
        let i = self.head;
        self.s[i * ns..(i + 1) * ns].copy_from_slice(&t.s);
        self.s2[i * ns..(i + 1) * ns].copy_from_slice(&t.s2);
        self.a[i * na..(i + 1) * na].copy_from_slice(&t.a);
        self.r[i] = t.r;
        self.done[i] = t.done;
        self.head = (self.head + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        true
    }

    /// The stored transition `i` (0 = oldest kept).
    pub fn get(&self, i: usize) -> Option<Transition> {
        if i >= self.len {
            return None;
        }
        let k = (self.head + self.capacity - self.len + i) % self.capacity;
        let (ns, na) = (self.state_dim, self.action_dim);
        Some(Transition {
            s: self.s[k * ns..(k + 1) * ns].to_vec(),
            a: self.a[k * na..(k + 1) * na].to_vec(),
            r: self.r[k],
            s2: self.s2[k * ns..(k + 1) * ns].to_vec(),
            done: self.done[k],
        })
    }

    /// Samples `n` tuples uniformly with replacement into `out`.
    pub fn sample<R: Rng>(&self, n: usize, rng: &mut R, out: &mut Batch) {
        let (ns, na) = (self.state_dim, self.action_dim);
        out.s.clear();
        out.a.clear();
        out.r.clear();
        out.s2.clear();
        out.done.clear();
        out.len = 0;
        if self.len == 0 {
            return;
        }
        for _ in 0..n {
            let k = rng.random_range(0..self.len);
            out.s.extend_from_slice(&self.s[k * ns..(k + 1) * ns]);
            out.s2.extend_from_slice(&self.s2[k * ns..(k + 1) * ns]);
            out.a.extend_from_slice(&self.a[k * na..(k + 1) * na]);
            out.r.push(self.r[k]);
            out.done.push(self.done[k]);
        }
        out.len = n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(x: f32) -> Transition {
        Transition {
            s: vec![x, x],
            a: vec![-x],
            r: x,
            s2: vec![x + 1.0, x + 1.0],
            done: x > 3.5,
        }
    }

    #[test]
    fn ring_buffer_keeps_the_newest() {
        let mut m = ReplayMemory::new(2, 1, 3);
        for i in 0..5 {
            assert!(m.push(&t(i as f32)));
        }
        assert_eq!(m.len(), 3);
        assert_eq!(m.get(0), Some(t(2.0)));
        assert_eq!(m.get(2), Some(t(4.0)));
        assert_eq!(m.get(3), None);
        assert!(!m.push(&Transition {
            s: vec![1.0],
            ..t(0.0)
        }));
        let mut b = Batch::default();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        m.sample(50, &mut rng, &mut b);
        assert_eq!((b.len, b.s.len(), b.a.len()), (50, 100, 50));
        assert!(b.r.iter().all(|r| (2.0..=4.0).contains(r)));
        for (i, r) in b.r.iter().enumerate() {
            assert_eq!(b.a[i], -r);
            assert_eq!(b.done[i], *r > 3.5);
        }
    }
}
