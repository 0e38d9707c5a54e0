//! Batched shadow rasterization and cost kernels, on wgpu compute (WGSL) and on the CPU (rayon).
//!
//! So far: the stage ([`stage`]: point light, screen, props), the target ([`target`]: mask,
//! signed distance field, contours with normals and curvature), headless GPU acquisition
//! ([`gpu`]), the fixed-point CPU shadow rasterizer ([`raster`]) and the per-actor area /
//! coverage XOR reduction ([`reduce`]) that the shadow costs build on. The GPU rasterizer and the
//! remaining cost kernels come with issue 4.

pub mod gpu;
pub mod lod;
pub mod picture;
pub mod raster;
pub mod reduce;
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
