//! Shadow theatre (thesis ch. 3): finds poses of several skinned humans standing between a point
//! light and a screen whose combined shadow matches a target silhouette, balanced and plausible.
//! It minimises the energy of Eq. 3.1 (contour, coverage, coherence, visibility, physics and hint
//! terms, Eqs. 3.2–3.7) with CMA-ES (λ = 40) over all actors at once, refines occluded chains and
//! reduced degrees of freedom, adapts principal poses to a target sequence by generalized-cone
//! barycentric transfer, IK and per-frame optimisation (Alg. 1, Eqs. 3.8–3.11), and exports the
//! result as a glTF scene or printable STL/OBJ. Its implementation is tracked by issue 5.

pub mod actor;
pub mod animate;
pub mod casting;
pub mod energy;
pub mod export;
pub mod morph;
pub mod physics;
pub mod solver;
