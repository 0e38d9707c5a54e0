//! `choreo-viewer [MOTION.bvh] [--body BODY.glb] [--screenshot PATH --frames N]`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser;
use viewer::app::{EframeApp, ScreenshotRequest, ViewerApp, ViewerOptions};

/// Plays a BVH motion on the skinned body in a 3D view (orbit camera, timeline).
#[derive(Parser, Debug)]
#[command(name = "choreo-viewer", version, about)]
struct Cli {
    /// Motion to play (.bvh). Without it a procedural demo figure is shown.
    motion: Option<PathBuf>,
    /// Skinned body (.glb/.gltf) the motion is bound to.
    #[arg(long, default_value = "assets/body/makehuman_cmu_mb.glb")]
    body: PathBuf,
    /// Render `--frames` frames, save a PNG of the window here, check it is not blank, exit.
    #[arg(long, requires = "frames")]
    screenshot: Option<PathBuf>,
    /// Frames to render before the screenshot.
    #[arg(long, requires = "screenshot")]
    frames: Option<u64>,
    /// Start paused on this frame.
    #[arg(long)]
    pause_at: Option<usize>,
}

fn load(cli: &Cli) -> anyhow::Result<viewer::ViewerScene> {
    match &cli.motion {
        Some(motion) => viewer::load::load_scene(motion, &cli.body),
        None => Ok(viewer::demo_scene()),
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let scene = load(&cli)?;
    let options = ViewerOptions {
        paused_at: cli.pause_at,
        screenshot: cli
            .screenshot
            .clone()
            .zip(cli.frames)
            .map(|(path, frames)| ScreenshotRequest { path, frames }),
    };
    let wants_screenshot = options.screenshot.is_some();
    let outcome = std::sync::Arc::new(std::sync::Mutex::new(None));
    let outcome_slot = outcome.clone();
    let native_options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("choreo-viewer")
            .with_inner_size([1280.0, 800.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "choreo-viewer",
        native_options,
        Box::new(move |cc| {
            if cc.wgpu_render_state.is_none() {
                return Err("eframe started without a wgpu render state".into());
            }
            if let Some(rs) = &cc.wgpu_render_state {
                let info = rs.adapter.get_info();
                eprintln!(
                    "choreo-viewer: adapter {} ({:?}, {:?})",
                    info.name, info.backend, info.device_type
                );
            }
            let app = ViewerApp::new(cc.wgpu_render_state.as_ref(), scene, options);
            if let (Some(app_slot), Ok(mut main_slot)) =
                (app.screenshot_outcome(), outcome_slot.lock())
            {
                *main_slot = Some(app_slot);
            }
            Ok(Box::new(EframeApp(app)))
        }),
    )
    .map_err(|e| anyhow::anyhow!("eframe: {e}"))?;

    if wants_screenshot {
        let slot = outcome
            .lock()
            .map_err(|_| anyhow::anyhow!("screenshot state poisoned"))?
            .take()
            .context("the viewer never started")?;
        let result = slot
            .lock()
            .map_err(|_| anyhow::anyhow!("screenshot state poisoned"))?
            .take()
            .context("the window closed before the screenshot was taken")?;
        let (path, stats) = result.map_err(|e| anyhow::anyhow!(e))?;
        println!(
            "screenshot {}: 3D view {} px, {} background, {} drawn",
            path.display(),
            stats.total,
            stats.background,
            stats.content
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("choreo-viewer: {e:#}");
            ExitCode::FAILURE
        }
    }
}
