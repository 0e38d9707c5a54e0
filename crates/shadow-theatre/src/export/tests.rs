use super::print::field::{Lattice, SampledField};
use super::print::{
    PrintOptions, build_print_mesh, marching_tetrahedra, mesh_stats, self_intersections,
};
use super::*;
use glam::{DQuat, DVec3};
use skeleton::data::test_assets_dir;
use std::sync::OnceLock;

pub(crate) fn body() -> &'static SkinnedMesh {
    static BODY: OnceLock<SkinnedMesh> = OnceLock::new();
    BODY.get_or_init(|| {
        skeleton::mesh::load_gltf(&test_assets_dir().join("body/makehuman_cmu_mb.glb")).unwrap()
    })
}

fn rotate(pose: &mut Pose, body: &SkinnedMesh, joint: &str, q: DQuat) {
    let j = body.skeleton.find(joint).unwrap();
    pose.rotations[j] *= q;
}

/// Two actors standing on the floor: one raising an arm, one turned and bending a knee; `phase`
/// moves the arm (for sequences).
pub(crate) fn two_actor_solution(phase: f64) -> ShadowSolution {
    let b = body();
    let mut actors = Vec::new();
    for a in 0..2 {
        let mut pose = b.rest_pose.clone();
        if a == 0 {
            rotate(&mut pose, b, "LeftArm", DQuat::from_rotation_z(1.0 + phase));
            rotate(&mut pose, b, "RightForeArm", DQuat::from_rotation_x(-0.8));
        } else {
            rotate(&mut pose, b, "RightUpLeg", DQuat::from_rotation_x(-0.6));
            rotate(&mut pose, b, "RightLeg", DQuat::from_rotation_x(1.0));
            rotate(&mut pose, b, "Spine", DQuat::from_rotation_y(0.3 * phase));
        }
        let heading = DQuat::from_rotation_y(if a == 0 { 0.2 } else { -1.2 });
        let mut actor = PosedActor {
            pose,
            world_from_root: RigidTransform::new(
                heading,
                DVec3::new(-0.45 + 0.9 * a as f64, 0.0, 0.3),
            ),
        };
        // Stand on the floor: lowest vertex at y = 0.
        let min_y = posed_vertices(b, &actor)
            .iter()
            .map(|v| f64::from(v.y))
            .fold(f64::INFINITY, f64::min);
        actor.world_from_root.translation.y -= min_y;
        actors.push(actor);
    }
    ShadowSolution {
        stage: Stage::default(),
        actors,
        energies: [("contour".to_string(), 1.5), ("coverage".to_string(), 0.25)]
            .into_iter()
            .collect(),
        actor_shadow_area: vec![1200, 1350],
        iou: 0.93,
    }
}

#[test]
fn body_mesh_is_closed_and_outward() {
    let b = body();
    let p: Vec<DVec3> = b.positions.iter().map(|v| v.as_dvec3()).collect();
    let t: Vec<[u32; 3]> = b
        .indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let s = mesh_stats(&p, &t);
    eprintln!("body: {s:?}");
    assert_eq!(s.bad_edges, 0);
    assert_eq!(s.components, 1);
    assert_eq!(s.euler_characteristic, 2);
    // An adult body: 50–100 litres.
    assert!(s.volume > 0.05 && s.volume < 0.1, "volume {}", s.volume);
}

#[test]
fn sphere_volume_matches_analytic() {
    let (r, h) = (10.0, 1.0);
    let lattice = Lattice {
        origin: DVec3::splat(-12.3),
        h,
        dims: [26, 26, 26],
    };
    let mut field = SampledField::empty(lattice);
    field.union_sdf(DVec3::splat(-r), DVec3::splat(r), |p| r - p.length());
    let mesh = marching_tetrahedra(&field);
    let s = mesh_stats(&mesh.positions, &mesh.triangles);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    eprintln!(
        "sphere: {} triangles, volume {} vs {exact}",
        s.triangles, s.volume
    );
    assert_eq!(s.bad_edges, 0);
    assert_eq!((s.components, s.euler_characteristic), (1, 2));
    assert!((s.volume / exact - 1.0).abs() < 0.01, "volume {}", s.volume);
    let area = 4.0 * std::f64::consts::PI * r * r;
    assert!(
        (s.surface_area / area - 1.0).abs() < 0.05,
        "area {}",
        s.surface_area
    );
}

#[test]
fn smoothing_along_edges_brings_a_coarse_sphere_closer_and_keeps_it_closed() {
    let (r, h) = (6.0, 1.0);
    let mut field = SampledField::empty(Lattice {
        origin: DVec3::new(-8.31, -8.17, -8.07),
        h,
        dims: [18, 18, 18],
    });
    // A binary-ish field (the clamp makes far samples ±1): a blocky start.
    field.union_sdf(DVec3::splat(-r), DVec3::splat(r), |p| {
        if p.length() < r { h } else { -h }
    });
    let (mut mesh, edges) = super::print::marching_tetrahedra_with_edges(&field);
    let rms = |m: &super::print::TriMesh| {
        (m.positions
            .iter()
            .map(|p| (p.length() - r).powi(2))
            .sum::<f64>()
            / m.positions.len() as f64)
            .sqrt()
    };
    let before = rms(&mesh);
    super::print::smooth_along_edges(&mut mesh, &edges, 3, |_| false);
    let after = rms(&mesh);
    eprintln!("sphere RMS radial error: {before:.3} → {after:.3}");
    assert!(after < 0.9 * before, "{before} → {after}");
    let s = mesh_stats(&mesh.positions, &mesh.triangles);
    assert_eq!(
        (s.bad_edges, s.components, s.euler_characteristic),
        (0, 1, 2)
    );
    assert_eq!(self_intersections(&mesh.positions, &mesh.triangles), 0);
}

fn cube_triangles(lo: DVec3, hi: DVec3) -> Vec<[DVec3; 3]> {
    let c = |m: usize| {
        DVec3::new(
            if m & 1 == 0 { lo.x } else { hi.x },
            if m & 2 == 0 { lo.y } else { hi.y },
            if m & 4 == 0 { lo.z } else { hi.z },
        )
    };
    // Outward quads (counter-clockwise seen from outside).
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[c(q[0]), c(q[1]), c(q[2])], [c(q[0]), c(q[2]), c(q[3])]])
        .collect()
}

#[test]
fn overlapping_meshes_voxelize_to_their_union() {
    let mut tris = cube_triangles(DVec3::ZERO, DVec3::splat(10.0));
    let (lo, hi) = (DVec3::new(5.0, 4.3, 3.1), DVec3::new(15.2, 14.7, 13.9));
    tris.extend(cube_triangles(lo, hi));
    let overlap = (DVec3::splat(10.0) - lo).element_product();
    let exact = 1000.0 + (hi - lo).element_product() - overlap;
    // Each cube is closed and outward.
    let flat: Vec<DVec3> = tris.iter().flatten().copied().collect();
    let one = mesh_stats(
        &flat[..36],
        &(0..12)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect::<Vec<_>>(),
    );
    assert!((one.volume - 1000.0).abs() < 1e-9);
    let lattice = Lattice {
        origin: DVec3::splat(-2.13),
        h: 0.5,
        dims: [40, 40, 40],
    };
    let mut field = SampledField::empty(lattice);
    field.union_triangles(&tris);
    let mesh = marching_tetrahedra(&field);
    let s = mesh_stats(&mesh.positions, &mesh.triangles);
    eprintln!("union of boxes: volume {} (exact {exact})", s.volume);
    assert_eq!(self_intersections(&mesh.positions, &mesh.triangles), 0);
    // The two input boxes as one triangle soup do intersect.
    let soup: Vec<[u32; 3]> = (0..24).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    assert!(self_intersections(&flat, &soup) >= 6);
    assert_eq!(s.bad_edges, 0);
    assert_eq!((s.components, s.euler_characteristic), (1, 2));
    assert!((s.volume / exact - 1.0).abs() < 0.02, "volume {}", s.volume);
}

#[test]
fn voxelized_body_keeps_the_mesh_volume() {
    let b = body();
    let tris: Vec<[DVec3; 3]> = b
        .indices
        .chunks_exact(3)
        .map(|c| [0, 1, 2].map(|k| b.positions[c[k] as usize].as_dvec3() * 1000.0))
        .collect();
    let p: Vec<DVec3> = b.positions.iter().map(|v| v.as_dvec3() * 1000.0).collect();
    let t: Vec<[u32; 3]> = b
        .indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let exact = mesh_stats(&p, &t).volume;
    let h = 8.0;
    let lo = p.iter().fold(DVec3::INFINITY, |a, &v| a.min(v)) - DVec3::splat(2.0 * h);
    let hi = p.iter().fold(DVec3::NEG_INFINITY, |a, &v| a.max(v));
    let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / h).ceil() as usize + 3);
    let mut field = SampledField::empty(Lattice {
        origin: lo,
        h,
        dims,
    });
    field.union_triangles(&tris);
    let mesh = marching_tetrahedra(&field);
    let s = mesh_stats(&mesh.positions, &mesh.triangles);
    eprintln!(
        "body at {h} mm: volume {} vs mesh {exact}, {} components",
        s.volume, s.components
    );
    assert_eq!(s.bad_edges, 0);
    assert!(
        (s.volume / exact - 1.0).abs() < 0.03,
        "volume {} vs {exact}",
        s.volume
    );
}

#[test]
fn two_actor_print_is_one_closed_manifold_on_the_plate() {
    let sol = two_actor_solution(0.0);
    let options = PrintOptions {
        voxel_mm: 1.5,
        ..PrintOptions::default()
    };
    let (mesh, report) = build_print_mesh(body(), &sol, &options).unwrap();
    let s = &report.stats;
    eprintln!("print: {report:?}");
    assert_eq!(
        s.bad_edges, 0,
        "every edge in exactly two triangles, opposite directions"
    );
    assert_eq!(s.components, 1, "bodies, supports and plate are one piece");
    assert_eq!(s.euler_characteristic % 2, 0);
    assert!(s.euler_characteristic <= 2);
    assert!(s.volume > 0.0, "outward normals");
    // Plate bottom at y = 0, the floor at the plate top.
    assert!(s.bbox_min[1].abs() < 1e-9, "min y {}", s.bbox_min[1]);
    assert_eq!(report.plate_max_mm[1], options.plate_thickness_mm);
    assert!((report.bodies_min_y_mm - options.plate_thickness_mm).abs() < 1e-3);
    // Two bodies of ~70 l at 1:10 (~70 cm³ each), plus the plate.
    let plate = (0..3)
        .map(|a| report.plate_max_mm[a] - report.plate_min_mm[a])
        .product::<f64>();
    let bodies = s.volume - plate;
    assert!(
        bodies > 100_000.0 && bodies < 200_000.0,
        "bodies {bodies} mm³"
    );
    // Bodies are ~1.75 m tall → ~178 mm with the plate.
    assert!(
        s.bbox_max[1] > 165.0 && s.bbox_max[1] < 195.0,
        "height {}",
        s.bbox_max[1]
    );
    assert!(report.supports.iter().any(|s| s.0 == 0) && report.supports.iter().any(|s| s.0 == 1));
    assert_eq!(self_intersections(&mesh.positions, &mesh.triangles), 0);
    // The raw skinned bodies do self-intersect (linear blend skinning at the bent knee, the
    // arms against the torso); the fused print does not.
    let raw: Vec<u32> = body().indices.clone();
    let tris: Vec<[u32; 3]> = raw.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let raw_hits: usize = sol
        .actors
        .iter()
        .map(|a| {
            let p: Vec<DVec3> = posed_vertices(body(), a)
                .iter()
                .map(|v| v.as_dvec3())
                .collect();
            self_intersections(&p, &tris)
        })
        .sum();
    eprintln!("raw skinned bodies: {raw_hits} self-intersecting triangle pairs");
    assert!(raw_hits > 0);
    let out = skeleton::data::workspace_root().join("target/test-pictures");
    std::fs::create_dir_all(&out).unwrap();
    preview::write_views_png(&out.join("shadow_print_two_actors.png"), &mesh, 400).unwrap();
}

/// Reads a binary STL back, merging corners with equal coordinates.
fn read_stl(bytes: &[u8]) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    assert_eq!(bytes.len(), 84 + 50 * n);
    let mut ids = std::collections::HashMap::new();
    let (mut p, mut t) = (Vec::new(), Vec::new());
    for k in 0..n {
        let rec = &bytes[84 + 50 * k..];
        let f = |i: usize| f32::from_le_bytes(rec[4 * i..4 * i + 4].try_into().unwrap());
        let tri = [1, 2, 3].map(|c| {
            let key = [f(3 * c), f(3 * c + 1), f(3 * c + 2)].map(f32::to_bits);
            *ids.entry(key).or_insert_with(|| {
                p.push(DVec3::new(
                    f(3 * c).into(),
                    f(3 * c + 1).into(),
                    f(3 * c + 2).into(),
                ));
                (p.len() - 1) as u32
            })
        });
        t.push(tri);
    }
    (p, t)
}

#[test]
fn stl_and_obj_files_reread_as_the_same_closed_mesh() {
    let sol = two_actor_solution(0.5);
    let dir = tempfile::tempdir().unwrap();
    let options = PrintOptions {
        voxel_mm: 2.5,
        ..PrintOptions::default()
    };
    let stl = dir.path().join("model.stl");
    let report = export_print(&stl, body(), &sol, &options).unwrap();
    let (p, t) = read_stl(&std::fs::read(&stl).unwrap());
    let s = mesh_stats(&p, &t);
    assert_eq!(s.triangles, report.stats.triangles);
    assert_eq!(s.vertices, report.stats.vertices);
    assert_eq!((s.bad_edges, s.components), (0, 1));
    assert!((s.volume / report.stats.volume - 1.0).abs() < 1e-5);
    let obj = dir.path().join("model.obj");
    export_print(&obj, body(), &sol, &options).unwrap();
    let text = std::fs::read_to_string(&obj).unwrap();
    let (mut p, mut t) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"v") => p.push(DVec3::new(
                w[1].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )),
            Some(&"f") => t.push([1, 2, 3].map(|k| w[k].parse::<u32>().unwrap() - 1)),
            _ => {}
        }
    }
    let s = mesh_stats(&p, &t);
    assert_eq!(
        (s.bad_edges, s.components, s.triangles),
        (0, 1, report.stats.triangles)
    );
    assert!((s.volume / report.stats.volume - 1.0).abs() < 1e-3);
    let err = export_print(&dir.path().join("model.ply"), body(), &sol, &options).unwrap_err();
    assert!(err.to_string().contains("extension"), "{err}");
}

#[test]
fn bvh_rereads_with_the_solution_joint_positions() {
    let b = body();
    let frames = [two_actor_solution(0.0), two_actor_solution(0.7)];
    let dir = tempfile::tempdir().unwrap();
    let paths = export_bvh(dir.path(), b, &frames, 1.0 / 30.0).unwrap();
    assert_eq!(paths.len(), 2);
    for (a, path) in paths.iter().enumerate() {
        let back = skeleton::bvh::read_bvh(path, &skeleton::bvh::BvhOptions::default()).unwrap();
        assert_eq!(back.motion.poses.len(), 2);
        assert!((back.motion.frame_time - 1.0 / 30.0).abs() < 1e-6);
        for (f, sol) in frames.iter().enumerate() {
            let want = actor_world_from_joint(b, &sol.actors[a]);
            let got = skeleton::joint_positions(&back.motion.skeleton, &back.motion.poses[f]);
            assert_eq!(got.len(), want.len());
            let worst = got
                .iter()
                .zip(&want)
                .map(|(g, w)| g.distance(w.translation))
                .fold(0.0, f64::max);
            assert!(worst < 1e-3, "actor {a} frame {f}: {worst} m");
        }
    }
}

#[test]
fn solution_json_round_trips_and_names_bad_fields() {
    let sol = two_actor_solution(0.3);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("solution.json");
    write_solution_json(&path, &sol).unwrap();
    let back = read_solution_json(&path).unwrap();
    assert_eq!(back.actors.len(), 2);
    assert_eq!(back.energies, sol.energies);
    assert_eq!(back.actor_shadow_area, sol.actor_shadow_area);
    assert_eq!(back.stage, sol.stage);
    for (x, y) in back.actors.iter().zip(&sol.actors) {
        assert_eq!(x.pose.root_translation, y.pose.root_translation);
        assert_eq!(x.world_from_root.translation, y.world_from_root.translation);
        for (p, q) in x.pose.rotations.iter().zip(&y.pose.rotations) {
            assert!(p.dot(*q).abs() > 1.0 - 1e-12);
        }
    }
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replacen("\"iou\": 0.93", "\"iou\": \"high\"", 1);
    let err = parse_solution_json(&bad, "s.json").unwrap_err().to_string();
    assert!(
        err.starts_with("s.json:") && err.contains("at iou"),
        "{err}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["actors"][1]["pose"]["rotations"][3] = serde_json::json!([0.0, 0.0, 1.0]);
    let err = parse_solution_json(&serde_json::to_string_pretty(&v).unwrap(), "s.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("actors[1].pose.rotations[3]"), "{err}");
    v["actors"][1]["pose"]["rotations"][3] = serde_json::json!([0.0, 0.0, 0.0, 0.0]);
    let err = parse_solution_json(&v.to_string(), "s.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("actors[1].pose.rotations[3]") && err.contains("non-zero"),
        "{err}"
    );
    v["actors"][0]["world_from_root"]
        .as_object_mut()
        .unwrap()
        .remove("translation");
    let err = parse_solution_json(&v.to_string(), "s.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("actors[0].world_from_root") && err.contains("translation"),
        "{err}"
    );
}

#[test]
fn gltf_scene_has_actors_light_and_screen_and_reloads() {
    let b = body();
    let frames = [
        two_actor_solution(0.0),
        two_actor_solution(0.5),
        two_actor_solution(1.0),
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    export_gltf(&path, b, &frames, 0.1).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (json, bin) = super::gltf::split_glb(&bytes, "scene.glb").unwrap();
    assert_eq!(
        json["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        bin.len()
    );
    let nodes = json["nodes"].as_array().unwrap();
    let light = nodes.iter().find(|n| n["name"] == "light").unwrap();
    let l = Stage::default().light;
    assert_eq!(light["translation"], serde_json::json!([l.x, l.y, l.z]));
    assert_eq!(
        json["extensions"]["KHR_lights_punctual"]["lights"][0]["type"],
        "point"
    );
    assert_eq!(json["skins"].as_array().unwrap().len(), 2);
    let screen = nodes.iter().find(|n| n["name"] == "screen").unwrap();
    let acc =
        &json["accessors"][json["meshes"][screen["mesh"].as_u64().unwrap() as usize]["primitives"]
            [0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize];
    let close = |v: &serde_json::Value, want: [f64; 3]| {
        (0..3).all(|k| (v[k].as_f64().unwrap() - want[k]).abs() < 1e-5)
    };
    assert!(close(&acc["min"], [-2.0, 0.0, -1.0]), "{acc}");
    assert!(close(&acc["max"], [2.0, 4.0, -1.0]), "{acc}");
    // Three keyframes at 0, 0.1, 0.2 s.
    let input = &json["accessors"][json["animations"][0]["samplers"][0]["input"]
        .as_u64()
        .unwrap() as usize];
    assert_eq!(input["count"], 3);
    assert!((input["max"][0].as_f64().unwrap() - 0.2).abs() < 1e-6);
    let back = skeleton::mesh::load_gltf(&path).unwrap();
    assert_eq!(back.positions.len(), b.positions.len());
    assert_eq!(back.skeleton.len(), b.skeleton.len());
    if let Some(report) = validate(&path) {
        assert_eq!(report["issues"]["numErrors"], 0, "{report:#}");
        eprintln!("validator warnings: {}", report["issues"]["numWarnings"]);
    }
}

/// The Khronos glTF-Validator report when `tools/gltf-validate` is installed (required when
/// `CHOREO_REQUIRE_VALIDATOR=1`).
pub(crate) fn validate(path: &std::path::Path) -> Option<serde_json::Value> {
    let dir = skeleton::data::workspace_root().join("tools/gltf-validate");
    if !dir.join("node_modules/gltf-validator").is_dir() {
        let required = std::env::var("CHOREO_REQUIRE_VALIDATOR").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "CHOREO_REQUIRE_VALIDATOR=1 but {} has no node_modules: run npm install there",
            dir.display()
        );
        eprintln!("skipping glTF-Validator: run `cd tools/gltf-validate && npm install` to enable");
        return None;
    }
    let out = std::process::Command::new("node")
        .arg(dir.join("validate.js"))
        .arg(path)
        .output()
        .unwrap();
    Some(serde_json::from_slice(&out.stdout).unwrap())
}
