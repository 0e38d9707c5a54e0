//! Batched shadow rasterization and cost kernels, on wgpu compute (WGSL) and on the CPU (rayon).
//!
//! Data flow: [`stage::Stage`] + a skinned body → [`scene::ShadowScene`] (quantized rig,
//! projector, props); candidate poses → [`scene::PoseBatch`]; a target PNG →
//! [`target::Target`] → [`eval::CostTarget`]. A [`eval::ShadowBackend`] ([`cpu::CpuBackend`] or
//! [`gpu_backend::GpuBackend`]) renders and scores the whole batch in integer arithmetic
//! ([`fixed`], [`raster`]) and returns identical [`eval::RawEval`]s, turned into the cost terms of
//! Eqs. 3.2–3.4 by [`eval::ShadowTerms`]. [`lod`] decimates the body for optimization;
//! [`picture`] draws overlays, mismatch maps and contact sheets.

pub mod cpu;
pub mod eval;
pub mod fixed;
pub mod gpu;
pub mod gpu_backend;
pub mod lod;
pub mod picture;
pub mod raster;
pub mod reduce;
pub mod scene;
pub mod stage;
pub mod target;

pub use gpu::{GpuContext, GpuError, test_context};
pub use lod::{
    LodError, LodMethod, LodOptions, LodReport, decimate, decimate_with, evaluation_poses,
    silhouette_iou,
};
pub use picture::{
    PictureError, contact_sheet, mismatch_map, shadow_overlay, shadow_overlay_scaled, write_png,
};
pub use raster::{
    ActorMesh, RasterError, RasterStats, Rasterizer, ShadowImage, rasterize_actors,
    rasterize_actors_serial,
};
pub use reduce::{ACTOR_BITS, CoverageCounts, GpuCoverage, ReduceError, coverage_counts_cpu};
