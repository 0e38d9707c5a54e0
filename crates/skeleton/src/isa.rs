//! The SIMD instruction set a hand-written kernel runs on (the MLP's products, DivRank's
//! gathers), chosen at run time. A value other than [`Isa::scalar`] can only be obtained when
//! the CPU supports it, which is what makes dispatching on [`Isa::kind`] sound.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Isa(IsaKind);

/// What an [`Isa`] is; match on it to dispatch (it cannot be turned back into an [`Isa`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IsaKind {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    /// Plain code (the reference every SIMD path is tested against).
    pub fn scalar() -> Isa {
        Isa(IsaKind::Scalar)
    }

    /// Every instruction set this CPU can run, narrowest first: scalar, AVX2 + FMA, AVX-512F.
    pub fn available() -> Vec<Isa> {
        #[allow(unused_mut)]
        let mut v = vec![Isa(IsaKind::Scalar)];
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                v.push(Isa(IsaKind::Avx2));
            }
            if is_x86_feature_detected!("avx512f") {
                v.push(Isa(IsaKind::Avx512));
            }
        }
        v
    }

    /// The widest available instruction set.
    pub fn best() -> Isa {
        Isa::available()
            .last()
            .copied()
            .unwrap_or(Isa(IsaKind::Scalar))
    }

    /// `scalar`, `avx2` or `avx512`, if available on this CPU.
    pub fn from_name(name: &str) -> Option<Isa> {
        Isa::available().into_iter().find(|i| i.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self.0 {
            IsaKind::Scalar => "scalar",
            #[cfg(target_arch = "x86_64")]
            IsaKind::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            IsaKind::Avx512 => "avx512",
        }
    }

    pub fn kind(self) -> IsaKind {
        self.0
    }
}

impl Default for Isa {
    fn default() -> Isa {
        Isa::best()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_best_is_widest() {
        let all = Isa::available();
        assert_eq!(all.first(), Some(&Isa::scalar()));
        assert_eq!(Isa::best(), *all.last().unwrap());
        for isa in all {
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert_eq!(Isa::from_name("sse9"), None);
    }
}
