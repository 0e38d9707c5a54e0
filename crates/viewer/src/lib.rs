//! choreo-viewer: plays motions on the skinned body in a wgpu 3D view inside egui.
//!
//! Modules: [`camera`] (orbit camera), [`scene`] (animation sources, demo figure),
//! [`render`] (wgpu pipelines in an egui-wgpu paint callback), [`app`] (UI, screenshot mode),
//! and [`load`] (BVH + glTF body via the `skeleton` crate).

pub mod app;
pub mod camera;
pub mod load;
pub mod render;
pub mod scene;

pub use app::{ViewerApp, ViewerOptions};
pub use scene::{DemoFigure, ViewerScene};

/// The procedural demo scene used when no motion file is given.
pub fn demo_scene() -> ViewerScene {
    ViewerScene::new("demo figure (procedural walk)", Box::new(DemoFigure::new()))
}
