//! Batched shadow rasterization and cost kernels, on wgpu compute (WGSL) and on the CPU (rayon).
//!
//! So far: headless GPU acquisition ([`gpu`]) and the per-actor area / coverage XOR reduction
//! ([`reduce`]) that the shadow costs build on. The rasterizer and the remaining cost kernels
//! come with the shadow-theatre issue.

pub mod gpu;
pub mod reduce;

pub use gpu::{GpuContext, GpuError, test_context};
pub use reduce::{ACTOR_BITS, CoverageCounts, GpuCoverage, ReduceError, coverage_counts_cpu};
