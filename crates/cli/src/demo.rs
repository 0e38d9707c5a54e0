//! `choreo demo`: the main job on embedded defaults (no files needed).
//!
//! Poses the embedded body (rest; arms raised ±40° about Z), writes their front silhouettes,
//! exports two characters performing a procedural arm-wave as one animated glTF scene, and
//! solves the shadow theatre for the embedded triangle target (`shadow_triangle/`).

use crate::motion_io::{load_body, write_atomic};
use crate::silhouette::render_pose;
use anyhow::{Context, Result};
use glam::{DQuat, DVec3};
use skeleton::gltf_export::{AnimatedCharacter, write_glb};
use skeleton::mesh::SkinnedMesh;
use skeleton::silhouette::View;
use skeleton::{Motion, Pose, RigidTransform};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Seconds of animation in the glTF scene.
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Time budget of the shadow-theatre solve of the embedded triangle, seconds (0 skips it).
    #[arg(long, default_value_t = 120.0)]
    pub shadow_seconds: f64,
}

/// The triangle target of the shipped set (Apache-2.0, see assets/targets/NOTICE.md).
const EMBEDDED_TRIANGLE: &[u8] = include_bytes!("../../../assets/targets/triangle.png");

pub fn run(args: &DemoArgs) -> Result<()> {
    let body = load_body(None)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let raised = arms_raised(&body, 40.0)?;
    for (name, pose) in [("rest", body.rest_pose.clone()), ("arms_raised40", raised)] {
        let path = args.out.join(format!("silhouette_front_{name}.png"));
        render_pose(&body, &pose, View::Front, 512, false).write_png(&path)?;
        println!("wrote {}", path.display());
    }
    let wave = arm_wave(&body, args.seconds)?;
    let characters: Vec<AnimatedCharacter> = [-0.6, 0.6]
        .into_iter()
        .map(|x| AnimatedCharacter {
            mesh: body.clone(),
            motion: wave.clone(),
            world_from_root: RigidTransform::from_translation(DVec3::new(x, 0.0, 0.0)),
        })
        .collect();
    let scene = args.out.join("two_actors_wave.glb");
    write_glb(&scene, &characters)?;
    println!(
        "wrote {} ({} characters)",
        scene.display(),
        characters.len()
    );
    if args.shadow_seconds > 0.0 {
        shadow_triangle(args)?;
    }
    let summary = serde_json::json!({
        "silhouettes": ["silhouette_front_rest.png", "silhouette_front_arms_raised40.png"],
        "scene": "two_actors_wave.glb",
        "frames": wave.frame_count(),
        "fps": wave.fps(),
        "shadow": (args.shadow_seconds > 0.0).then_some("shadow_triangle/summary.json"),
    });
    write_atomic(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )
}

/// `choreo shadow solve` on the embedded triangle with the default stage and body.
fn shadow_triangle(args: &DemoArgs) -> Result<()> {
    use crate::shadow::PlacementArgs;
    use crate::shadow_solve::{SearchArgs, ShadowSolveArgs, run};
    let target = args.out.join("target_triangle.png");
    write_atomic(&target, EMBEDDED_TRIANGLE)?;
    let placement = shadow_raster::target::PlacementOptions::default();
    run(&ShadowSolveArgs {
        target,
        search: SearchArgs {
            placement: PlacementArgs {
                target_height: placement.height_m,
                target_x: placement.center_x_m,
            },
            stage: None,
            settings: None,
            actors: "auto".to_owned(),
            max_actors: shadow_theatre::solver::SolveOptions::default().max_actors,
            trials: 2,
            seed: 1,
            generations: 250,
            time_budget: Some(args.shadow_seconds),
            no_refine: false,
            no_cast: false,
            cast_beam: shadow_theatre::casting::CastingOptions::default().beam,
            backend: "cpu".to_owned(),
            body: None,
            lod: shadow_raster::lod::DEFAULT_LOD_TRIANGLES,
        },
        out: args.out.join("shadow_triangle"),
        json: false,
    })
}

fn joint(body: &SkinnedMesh, name: &str) -> Result<usize> {
    body.skeleton
        .find(name)
        .with_context(|| format!("the body has no joint '{name}'"))
}

/// LeftArm +`degrees`, RightArm −`degrees` about Z (the reference silhouette's pose).
fn arms_raised(body: &SkinnedMesh, degrees: f64) -> Result<Pose> {
    let mut pose = body.rest_pose.clone();
    let (left, right) = (joint(body, "LeftArm")?, joint(body, "RightArm")?);
    pose.rotations[left] *= DQuat::from_rotation_z(degrees.to_radians());
    pose.rotations[right] *= DQuat::from_rotation_z(-degrees.to_radians());
    Ok(pose)
}

/// Both arms swinging ±40° about Z at 0.5 Hz, 30 fps.
fn arm_wave(body: &SkinnedMesh, seconds: f64) -> Result<Motion> {
    let fps = 30.0;
    let frames = (seconds.max(0.0) * fps).round() as usize + 1;
    let poses = (0..frames)
        .map(|k| {
            let phase = std::f64::consts::TAU * 0.5 * k as f64 / fps;
            arms_raised(body, 40.0 * phase.sin())
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Motion {
        skeleton: body.skeleton.clone(),
        poses,
        frame_time: 1.0 / fps,
    })
}
