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

/// Fixed-capacity ring buffer of transitions, stored flat; the buffers grow as it fills, so a
/// young memory (and its checkpoint) holds only what was pushed.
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
            s: Vec::new(),
            a: Vec::new(),
            r: Vec::new(),
            s2: Vec::new(),
            done: Vec::new(),
        }
    }

    /// Checks the buffers against the sizes (for memories read from a file): every slot up to
    /// `len` present, `head` inside.
    pub fn validate(&self) -> Result<(), String> {
        let (ns, na, n) = (self.state_dim, self.action_dim, self.r.len());
        let ok = self.capacity > 0
            && self.len == n.min(self.capacity)
            && n <= self.capacity
            && (self.head == n % self.capacity || n == self.capacity && self.head < n)
            && self.s.len() == n * ns
            && self.s2.len() == n * ns
            && self.a.len() == n * na
            && self.done.len() == n;
        if ok {
            Ok(())
        } else {
            Err(format!(
                "replay memory: {} of capacity {} with head {} and buffers {}, {}, {}, {} \
                 (state {ns}, action {na}) do not fit together",
                self.len,
                self.capacity,
                self.head,
                self.s.len(),
                self.a.len(),
                self.s2.len(),
                self.done.len()
            ))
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
        if i == self.r.len() {
            // Still filling: append.
            self.s.extend_from_slice(&t.s);
            self.s2.extend_from_slice(&t.s2);
            self.a.extend_from_slice(&t.a);
            self.r.push(t.r);
            self.done.push(t.done);
        } else {
            self.s[i * ns..(i + 1) * ns].copy_from_slice(&t.s);
            self.s2[i * ns..(i + 1) * ns].copy_from_slice(&t.s2);
            self.a[i * na..(i + 1) * na].copy_from_slice(&t.a);
            self.r[i] = t.r;
            self.done[i] = t.done;
        }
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
        assert_eq!(m.validate(), Ok(()));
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

    #[test]
    fn a_young_memory_holds_only_what_was_pushed_and_bad_sizes_are_caught() {
        let mut m = ReplayMemory::new(2, 1, 1000);
        m.push(&t(1.0));
        m.push(&t(2.0));
        assert_eq!(m.validate(), Ok(()));
        let bytes = postcard::to_allocvec(&m).unwrap();
        assert!(bytes.len() < 100, "{} bytes for two tuples", bytes.len());
        assert_eq!(m.get(1), Some(t(2.0)));
        let mut bad = m.clone();
        bad.len = 5;
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.s.pop();
        assert!(bad.validate().is_err());
    }
}
