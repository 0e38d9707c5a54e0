//! Batched shadow rasterization and cost kernels, on wgpu compute (WGSL) and on the CPU (rayon).
//!
//! So far: the stage ([`stage`]: point light, screen, props), the target ([`target`]: mask,
//! signed distance field, contours with normals and curvature), headless GPU acquisition
//! ([`gpu`]) and the per-actor area / coverage XOR reduction ([`reduce`]) that the shadow costs
//! build on. The rasterizer and the remaining cost kernels come with issue 4.

pub mod gpu;
pub mod reduce;
pub mod stage;
pub mod target;

pub use gpu::{GpuContext, GpuError, test_context};
pub use reduce::{ACTOR_BITS, CoverageCounts, GpuCoverage, ReduceError, coverage_counts_cpu};
