//! The viewer UI with its 3D view rendered by egui_kittest's wgpu renderer (lavapipe in CI).

use egui_kittest::Harness;
use egui_kittest::wgpu::{WgpuTestRenderer, create_render_state, default_wgpu_setup};
use viewer::app::{ViewerApp, ViewerOptions, rect_to_px, view_stats};

const SIZE: [f32; 2] = [800.0, 500.0];

/// None (test skipped, reason printed) without an adapter, unless CHOREO_REQUIRE_GPU=1, which
/// panics instead. egui_kittest itself panics ("Failed to create render state") on a missing
/// adapter, so the check comes first.
fn gpu_or_skip(test: &str) -> bool {
    shadow_raster::gpu::test_context(test).is_some()
}

fn harness_with_demo(frame: usize) -> (Harness<'static, ViewerApp>, egui_wgpu::RenderState) {
    let render_state = create_render_state(
        default_wgpu_setup(),
        egui_wgpu::RendererOptions::PREDICTABLE,
    );
    let info = render_state.adapter.get_info();
    println!("kittest adapter: {} ({:?})", info.name, info.backend);
    let app = ViewerApp::new(
        Some(&render_state),
        viewer::demo_scene(),
        ViewerOptions {
            paused_at: Some(frame),
            screenshot: None,
        },
    );
    let harness = Harness::builder()
        .with_size(SIZE)
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(render_state.clone()))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    (harness, render_state)
}

#[test]
fn viewer_demo_snapshot() {
    if !gpu_or_skip("viewer_demo_snapshot") {
        return;
    }
    let (mut harness, _rs) = harness_with_demo(12);
    harness.run();
    harness.snapshot("viewer_demo");
}

#[test]
fn viewer_3d_view_is_not_blank() {
    if !gpu_or_skip("viewer_3d_view_is_not_blank") {
        return;
    }
    let (mut harness, _rs) = harness_with_demo(30);
    harness.run();
    assert_eq!(harness.state().frame(), 30);
    let rect = harness.state().view_rect().expect("view laid out");
    let image = harness.render().expect("render");
    let (w, h) = image.dimensions();
    let stats = view_stats(
        w as usize,
        h as usize,
        image.as_raw(),
        rect_to_px(rect, 1.0),
    );
    println!("{stats:?}");
    stats.check_not_blank().unwrap();
    // The figure (about 1.8 m, framed to fit) covers a good part of the view, not a speck.
    let content = stats.content as f64 / stats.total as f64;
    assert!(content > 0.03 && content < 0.8, "drawn fraction {content}");

    // Its middle column holds the figure: skin-coloured (warm) pixels along the vertical centre.
    let cx = ((rect.min.x + rect.max.x) * 0.5) as u32;
    let warm = (rect.min.y as u32..rect.max.y as u32)
        .filter(|&y| {
            let p = image.get_pixel(cx, y).0;
            i32::from(p[0]) - i32::from(p[2]) > 30
        })
        .count();
    assert!(warm > 50, "only {warm} warm pixels in the centre column");
}

#[test]
fn dragging_rotates_the_camera() {
    if !gpu_or_skip("dragging_rotates_the_camera") {
        return;
    }
    let (mut harness, _rs) = harness_with_demo(0);
    harness.run();
    let before = *harness.state().camera();
    let rect = harness.state().view_rect().expect("view laid out");
    let c = rect.center();
    harness.drag_at(c);
    harness.hover_at(c + egui::vec2(60.0, 0.0));
    harness.drop_at(c + egui::vec2(60.0, 0.0));
    harness.run();
    let after = *harness.state().camera();
    assert!(
        (after.yaw - before.yaw).abs() > 0.1,
        "{before:?} -> {after:?}"
    );
    assert!((after.distance - before.distance).abs() < 1e-6);
}
