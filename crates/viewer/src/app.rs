//! The egui UI: 3D view, timeline (scrubber, play/pause, fps), camera interaction, and the
//! `--screenshot` mode that renders N frames, saves the window as PNG and closes.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, mpsc};

use eframe::egui_wgpu;
use egui::{ColorImage, PointerButton, Sense};

use crate::camera::OrbitCamera;
use crate::render::{BACKGROUND, FrameGeometry, LineVertex, MeshIndices, MeshVertex, ViewCallback};
use crate::scene::{ViewerScene, vertex_normals};

/// Skeleton overlay colour (linear RGBA).
const BONE_COLOR: [f32; 4] = [1.0, 0.85, 0.1, 1.0];

/// Start-up options.
#[derive(Clone, Debug, Default)]
pub struct ViewerOptions {
    /// Start paused on this frame instead of playing from frame 0.
    pub paused_at: Option<usize>,
    pub screenshot: Option<ScreenshotRequest>,
}

/// `--screenshot PATH --frames N`.
#[derive(Clone, Debug)]
pub struct ScreenshotRequest {
    pub path: PathBuf,
    pub frames: u64,
}

/// What the screenshot mode ended with: the saved path and its pixel statistics, or why it failed.
pub type ScreenshotOutcome = Arc<Mutex<Option<Result<(PathBuf, ViewStats), String>>>>;

/// Pixel statistics of the 3D view region of a rendered image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewStats {
    pub total: usize,
    /// Pixels of the 3D view's clear colour.
    pub background: usize,
    /// Pixels drawn by the 3D pass (mesh, grid, skeleton): anything else.
    pub content: usize,
}

impl ViewStats {
    /// The view was drawn (its background shows) and has something in it.
    pub fn check_not_blank(&self) -> Result<(), String> {
        let bg = self.background as f64 / self.total.max(1) as f64;
        let content = self.content as f64 / self.total.max(1) as f64;
        if bg < 0.2 {
            return Err(format!(
                "3D view not drawn: only {:.1}% of its pixels have the view background",
                bg * 100.0
            ));
        }
        if content < 0.005 {
            return Err(format!(
                "3D view is blank: only {:.2}% of its pixels differ from the background",
                content * 100.0
            ));
        }
        Ok(())
    }
}

/// Counts background vs drawn pixels of an RGBA8 image inside `rect_px` = [x0, y0, x1, y1].
pub fn view_stats(width: usize, height: usize, rgba: &[u8], rect_px: [usize; 4]) -> ViewStats {
    let bg = BACKGROUND.map(|c| (c * 255.0).round() as i32);
    let [x0, y0, x1, y1] = rect_px;
    let (x1, y1) = (x1.min(width), y1.min(height));
    let mut stats = ViewStats {
        total: 0,
        background: 0,
        content: 0,
    };
    for y in y0..y1 {
        for x in x0..x1 {
            let i = (y * width + x) * 4;
            let Some(px) = rgba.get(i..i + 3) else {
                continue;
            };
            stats.total += 1;
            let d = (0..3)
                .map(|c| (i32::from(px[c]) - bg[c]).abs())
                .max()
                .unwrap_or(0);
            if d <= 3 {
                stats.background += 1;
            } else {
                stats.content += 1;
            }
        }
    }
    stats
}

struct ScreenshotState {
    request: ScreenshotRequest,
    rendered: u64,
    pending: Option<mpsc::Receiver<Arc<ColorImage>>>,
    finished: bool,
    outcome: ScreenshotOutcome,
}

/// The viewer application state.
pub struct ViewerApp {
    scene: ViewerScene,
    indices: Arc<MeshIndices>,
    camera: OrbitCamera,
    playing: bool,
    time: f64,
    frame: usize,
    geometry: Option<(usize, bool, Arc<FrameGeometry>)>,
    show_skeleton: bool,
    has_wgpu: bool,
    view_fps: f32,
    /// 3D view rectangle of the last pass, in points.
    view_rect: Option<egui::Rect>,
    screenshot: Option<ScreenshotState>,
}

impl ViewerApp {
    /// `render_state` is eframe's (or egui_kittest's); the 3D pipelines are installed into it.
    pub fn new(
        render_state: Option<&egui_wgpu::RenderState>,
        scene: ViewerScene,
        options: ViewerOptions,
    ) -> Self {
        if let Some(rs) = render_state {
            crate::render::ViewRenderer::install(rs);
        }
        let mut camera = OrbitCamera::default();
        if let Some((lo, hi)) = scene.bounds() {
            camera.frame_bounds(lo, hi);
        }
        let frame = options
            .paused_at
            .unwrap_or(0)
            .min(scene.frames().saturating_sub(1));
        let indices = Arc::new(MeshIndices {
            version: 1,
            indices: scene.indices().to_vec(),
        });
        Self {
            time: frame as f64 * scene.frame_time(),
            indices,
            scene,
            camera,
            playing: options.paused_at.is_none(),
            frame,
            geometry: None,
            show_skeleton: true,
            has_wgpu: render_state.is_some(),
            view_fps: 0.0,
            view_rect: None,
            screenshot: options.screenshot.map(|request| ScreenshotState {
                request,
                rendered: 0,
                pending: None,
                finished: false,
                outcome: Arc::new(Mutex::new(None)),
            }),
        }
    }

    /// Shared slot the screenshot mode writes its result to (for `main`).
    pub fn screenshot_outcome(&self) -> Option<ScreenshotOutcome> {
        self.screenshot.as_ref().map(|s| s.outcome.clone())
    }

    pub fn frame(&self) -> usize {
        self.frame
    }

    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    /// The 3D view's rectangle in points, after the first pass.
    pub fn view_rect(&self) -> Option<egui::Rect> {
        self.view_rect
    }

    fn geometry(&mut self) -> Arc<FrameGeometry> {
        if let Some((f, skel, g)) = &self.geometry
            && *f == self.frame
            && *skel == self.show_skeleton
        {
            return g.clone();
        }
        let positions = self.scene.skinned_vertices(self.frame);
        let normals = vertex_normals(&positions, self.scene.indices());
        let vertices = positions
            .iter()
            .zip(&normals)
            .map(|(p, n)| MeshVertex {
                position: p.to_array(),
                normal: n.to_array(),
            })
            .collect();
        let mut overlay = Vec::new();
        if self.show_skeleton {
            let joints = self.scene.joint_positions(self.frame);
            for [a, b] in self.scene.bones() {
                if let (Some(pa), Some(pb)) = (joints.get(a), joints.get(b)) {
                    for p in [pa, pb] {
                        overlay.push(LineVertex {
                            position: p.to_array(),
                            color: BONE_COLOR,
                        });
                    }
                }
            }
        }
        let g = Arc::new(FrameGeometry { vertices, overlay });
        self.geometry = Some((self.frame, self.show_skeleton, g.clone()));
        g
    }

    fn advance(&mut self, ui: &egui::Ui) {
        let (dt, unstable_dt) = ui.input(|i| (i.stable_dt, i.unstable_dt));
        if unstable_dt > 0.0 {
            let fps = 1.0 / unstable_dt;
            self.view_fps = if self.view_fps == 0.0 {
                fps
            } else {
                0.9 * self.view_fps + 0.1 * fps
            };
        }
        let n = self.scene.frames();
        if self.playing && n > 0 {
            let duration = n as f64 * self.scene.frame_time();
            self.time = (self.time + f64::from(dt)) % duration.max(1e-9);
            self.frame = ((self.time / self.scene.frame_time()) as usize).min(n - 1);
            ui.ctx().request_repaint();
        }
    }

    /// Draws the whole UI into `ui` (eframe's root ui, or egui_kittest's).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.advance(ui);
        egui::Panel::top("choreo-viewer top").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.strong("choreo-viewer");
                ui.separator();
                ui.label(&self.scene.name);
                ui.separator();
                ui.checkbox(&mut self.show_skeleton, "skeleton");
                if ui.button("frame all").clicked() {
                    self.reframe();
                }
            });
        });
        egui::Panel::bottom("choreo-viewer timeline").show(ui, |ui| self.timeline(ui));
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.view_3d(ui));
        self.screenshot_step(ui.ctx());
    }

    fn reframe(&mut self) {
        if let Some((lo, hi)) = self.scene.bounds() {
            self.camera.frame_bounds(lo, hi);
        }
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let label = if self.playing { "pause" } else { "play" };
            if ui.button(label).clicked() {
                self.playing = !self.playing;
            }
            let last = self.scene.frames().saturating_sub(1);
            let mut f = self.frame;
            ui.spacing_mut().slider_width = (ui.available_width() - 330.0).max(100.0);
            let slider = ui.add(egui::Slider::new(&mut f, 0..=last).text("frame"));
            if slider.changed() {
                self.frame = f.min(last);
                self.time = self.frame as f64 * self.scene.frame_time();
            }
            let motion_fps = 1.0 / self.scene.frame_time().max(1e-9);
            ui.label(format!(
                "{:.2} s · motion {motion_fps:.0} fps · view {:.0} fps",
                self.time, self.view_fps
            ));
        });
        ui.small("drag: rotate · right/middle or shift-drag: pan · scroll: zoom · double-click: frame all");
    }

    fn view_3d(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size();
        let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
        self.view_rect = Some(rect);
        let shift = ui.input(|i| i.modifiers.shift);
        let delta = response.drag_delta();
        if response.dragged_by(PointerButton::Primary) && !shift {
            self.camera.rotate(delta.x * 0.01, delta.y * 0.01);
        } else if response.dragged_by(PointerButton::Secondary)
            || response.dragged_by(PointerButton::Middle)
            || (response.dragged_by(PointerButton::Primary) && shift)
        {
            self.camera.pan(delta.x, delta.y, rect.height());
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 60.0);
            }
        }
        if response.double_clicked() {
            self.reframe();
        }
        if !self.has_wgpu {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no wgpu render state: the 3D view needs the wgpu renderer",
                egui::FontId::proportional(16.0),
                ui.visuals().warn_fg_color,
            );
            return;
        }
        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (rect.width() * ppp).round().max(0.0) as u32,
            (rect.height() * ppp).round().max(0.0) as u32,
        ];
        let aspect = rect.width() / rect.height().max(1.0);
        let callback = ViewCallback {
            frame: self.geometry(),
            indices: self.indices.clone(),
            clip_from_world: self.camera.clip_from_world(aspect),
            eye: self.camera.eye(),
            size_px,
        };
        ui.painter()
            .add(egui_wgpu::Callback::new_paint_callback(rect, callback));
    }

    fn screenshot_step(&mut self, ctx: &egui::Context) {
        let view_rect = self.view_rect;
        let Some(shot) = &mut self.screenshot else {
            return;
        };
        if shot.finished {
            return;
        }
        shot.rendered += 1;
        ctx.request_repaint();
        if shot.pending.is_none() && shot.rendered >= shot.request.frames {
            let (tx, rx) = mpsc::channel();
            ctx.request_screenshot(move |image| {
                // The receiver lives in the app until the screenshot arrives.
                let _ = tx.send(image);
            });
            shot.pending = Some(rx);
            return;
        }
        let Some(rx) = &shot.pending else {
            return;
        };
        let result = match rx.try_recv() {
            Ok(image) => save_and_check(
                &image,
                &shot.request.path,
                view_rect,
                ctx.pixels_per_point(),
            ),
            Err(mpsc::TryRecvError::Empty) if shot.rendered < shot.request.frames + 600 => return,
            Err(_) => Err(format!(
                "no screenshot arrived {} frames after requesting it",
                shot.rendered - shot.request.frames
            )),
        };
        if let Ok(mut slot) = shot.outcome.lock() {
            *slot = Some(result);
        }
        shot.finished = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}

/// Pixel rectangle [x0, y0, x1, y1] of a rect in points.
pub fn rect_to_px(rect: egui::Rect, pixels_per_point: f32) -> [usize; 4] {
    let px = |v: f32| (v * pixels_per_point).round().max(0.0) as usize;
    [
        px(rect.min.x),
        px(rect.min.y),
        px(rect.max.x),
        px(rect.max.y),
    ]
}

fn save_and_check(
    image: &ColorImage,
    path: &std::path::Path,
    view_rect: Option<egui::Rect>,
    pixels_per_point: f32,
) -> Result<(PathBuf, ViewStats), String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let buffer = image::RgbaImage::from_raw(w as u32, h as u32, rgba.clone())
        .ok_or_else(|| format!("screenshot of {w}x{h} has {} bytes", rgba.len()))?;
    skeleton::atomic::write_png_atomic(path, &buffer)
        .map_err(|e| format!("writing {}: {e}", path.display()))?;
    let rect = view_rect.ok_or("the 3D view was never laid out")?;
    let stats = view_stats(w, h, &rgba, rect_to_px(rect, pixels_per_point));
    stats
        .check_not_blank()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((path.to_path_buf(), stats))
}

/// eframe glue.
pub struct EframeApp(pub ViewerApp);

impl eframe::App for EframeApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_stats_counts_background_and_content() {
        let bg = BACKGROUND.map(|c| (c * 255.0).round() as u8);
        let (w, h) = (10, 10);
        let mut rgba = Vec::new();
        for i in 0..w * h {
            let px = if i % 10 < 3 {
                [200, 150, 120, 255]
            } else {
                [bg[0], bg[1], bg[2], 255]
            };
            rgba.extend(px);
        }
        let all = view_stats(w, h, &rgba, [0, 0, 10, 10]);
        assert_eq!(
            all,
            ViewStats {
                total: 100,
                background: 70,
                content: 30
            }
        );
        assert!(all.check_not_blank().is_ok());
        let right = view_stats(w, h, &rgba, [3, 0, 10, 10]);
        assert_eq!(right.content, 0);
        assert!(right.check_not_blank().is_err());
        // A region without the view background means the 3D pass never drew.
        let left = view_stats(w, h, &rgba, [0, 0, 3, 10]);
        assert!(left.check_not_blank().is_err());
    }
}
