use super::*;
use glam::DVec2;
use shadow_raster::target::Mask;

fn silhouette(name: &str) -> Mask {
    let path = skeleton::data::workspace_root()
        .join("assets/targets")
        .join(name);
    Mask::read_png(&path, 128).unwrap()
}

/// A 120 × 24 px bar with its left end at x = 20.
fn bar() -> Mask {
    Mask::from_fn(160, 80, |x, y| {
        (20..140).contains(&x) && (28..52).contains(&y)
    })
}

fn edge_lengths(mesh: &Triangulation, vertices: &[DVec2]) -> Vec<f64> {
    mesh.triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k] as usize, t[(k + 1) % 3] as usize)))
        .map(|(a, b)| vertices[a].distance(vertices[b]))
        .collect()
}

fn handles_near(mesh: &Triangulation, points: &[DVec2]) -> Vec<usize> {
    points
        .iter()
        .map(|&p| mesh.nearest_vertex(p).unwrap().0)
        .collect()
}

#[test]
fn handles_at_rest_reproduce_the_rest_shape() {
    let mesh =
        Triangulation::from_mask(&silhouette("rabbit.png"), &MeshOptions::default()).unwrap();
    let handles = handles_near(
        &mesh,
        &[
            DVec2::new(110.0, 150.0),
            DVec2::new(120.0, 45.0),
            DVec2::new(200.0, 215.0),
        ],
    );
    let arap = ArapDeformer::new(&mesh, &handles).unwrap();
    let targets: Vec<DVec2> = handles.iter().map(|&h| mesh.vertices[h]).collect();
    let step1 = arap.scale_free(&targets).unwrap();
    let out = arap.deform(&targets).unwrap();
    let worst = |v: &[DVec2]| {
        v.iter()
            .zip(&mesh.vertices)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max)
    };
    assert!(
        worst(&step1) < 1e-9,
        "step 1 moved a vertex by {}",
        worst(&step1)
    );
    assert!(worst(&out) < 1e-9, "moved a vertex by {}", worst(&out));
}

#[test]
fn a_rigid_motion_of_all_handles_moves_the_mesh_rigidly() {
    let mesh =
        Triangulation::from_mask(&silhouette("elephant_filled.png"), &MeshOptions::default())
            .unwrap();
    let handles = handles_near(
        &mesh,
        &[
            DVec2::new(60.0, 120.0),
            DVec2::new(150.0, 100.0),
            DVec2::new(205.0, 185.0),
        ],
    );
    let arap = ArapDeformer::new(&mesh, &handles).unwrap();
    let (angle, shift) = (0.6f64, DVec2::new(-17.5, 31.25));
    let rotation = DVec2::from_angle(angle);
    let centre = DVec2::new(128.0, 128.0);
    let moved = |p: DVec2| centre + rotation.rotate(p - centre) + shift;
    let targets: Vec<DVec2> = handles.iter().map(|&h| moved(mesh.vertices[h])).collect();
    let out = arap.deform(&targets).unwrap();
    let before = edge_lengths(&mesh, &mesh.vertices);
    let after = edge_lengths(&mesh, &out);
    let worst = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "edge length changed by {worst}");
    // And it is the rigid motion itself.
    let off = out
        .iter()
        .zip(&mesh.vertices)
        .map(|(o, r)| o.distance(moved(*r)))
        .fold(0.0, f64::max);
    assert!(off < 1e-6, "{off}");
}

#[test]
fn bending_a_bar_keeps_its_area_and_edge_lengths_close() {
    let mesh = Triangulation::from_mask(&bar(), &MeshOptions::default()).unwrap();
    // Left end clamped by two handles; the right end lifted by 30 px (a quarter of the length).
    let points = [
        DVec2::new(20.0, 28.0),
        DVec2::new(20.0, 52.0),
        DVec2::new(140.0, 28.0),
        DVec2::new(140.0, 52.0),
    ];
    let handles = handles_near(&mesh, &points);
    let arap = ArapDeformer::new(&mesh, &handles).unwrap();
    let lift = DVec2::new(-4.0, -30.0);
    let targets: Vec<DVec2> = handles
        .iter()
        .enumerate()
        .map(|(k, &h)| mesh.vertices[h] + if k >= 2 { lift } else { DVec2::ZERO })
        .collect();
    let out = arap.deform(&targets).unwrap();
    let ratio = mesh.area_with(&out) / mesh.area_with(&mesh.vertices);
    assert!((ratio - 1.0).abs() < 0.03, "area ratio {ratio}");
    let worst = mesh
        .triangles
        .iter()
        .map(|t| triangle_distortion(mesh.corners(t), t.map(|i| out[i as usize])))
        .fold(1.0, f64::max);
    assert!(worst < 1.5, "max distortion {worst}");
    // The step-1 result alone is scale-free: the scale adjustment step must not be worse.
    let step1 = arap.scale_free(&targets).unwrap();
    let spread = |v: &[DVec2]| {
        let before = edge_lengths(&mesh, &mesh.vertices);
        edge_lengths(&mesh, v)
            .iter()
            .zip(&before)
            .map(|(a, b)| (a / b - 1.0).powi(2))
            .sum::<f64>()
    };
    assert!(
        spread(&out) <= spread(&step1) + 1e-9,
        "{} vs {}",
        spread(&out),
        spread(&step1)
    );
    // The lifted end really moved.
    let tip = mesh.nearest_vertex(DVec2::new(140.0, 40.0)).unwrap().0;
    assert!((out[tip] - mesh.vertices[tip] - lift).length() < 3.0);
}

#[test]
fn the_rest_mesh_covers_the_mask_and_keeps_holes() {
    for (name, holes) in [
        ("rabbit.png", 1),
        ("elephant_filled.png", 0),
        ("rabbit_filled.png", 0),
    ] {
        let mask = silhouette(name);
        let mesh = Triangulation::from_mask(&mask, &MeshOptions::default()).unwrap();
        let stats = mesh.stats();
        let (labels, _) = mask.components();
        let largest = (1..=labels.iter().copied().max().unwrap())
            .max_by_key(|&l| labels.iter().filter(|&&m| m == l).count())
            .unwrap();
        let component = Mask {
            data: labels.iter().map(|&l| l == largest).collect(),
            ..mask.clone()
        };
        let raster = rasterize_triangles(&mesh.triangles, &mesh.vertices, mask.width, mask.height);
        let iou = mask_iou(&raster, &component);
        assert!(iou >= 0.97, "{name}: IoU {iou}");
        assert_eq!(stats.holes, holes, "{name}: {stats:?}");
        assert!(stats.min_angle_deg > 15.0, "{name}: {stats:?}");
        assert!(stats.triangles > 200, "{name}: {stats:?}");
        assert!(mesh.triangles.iter().all(|t| {
            let [a, b, c] = mesh.corners(t);
            (b - a).perp_dot(c - a) > 0.0
        }));
    }
}

#[test]
fn shared_edges_are_rasterized_exactly_once() {
    // A 4 × 4 square split on its diagonal through four pixel centres.
    let v = [
        DVec2::ZERO,
        DVec2::new(4.0, 0.0),
        DVec2::new(4.0, 4.0),
        DVec2::new(0.0, 4.0),
    ];
    let upper = rasterize_triangles(&[[0, 2, 1]], &v, 4, 4);
    let lower = rasterize_triangles(&[[0, 3, 2]], &v, 4, 4);
    assert_eq!(upper.count() + lower.count(), 16);
    let both = rasterize_triangles(&[[0, 2, 1], [0, 3, 2]], &v, 4, 4);
    assert_eq!(both.count(), 16);
}

#[test]
fn a_sequence_is_consistent_and_round_trips() {
    let keys = HandleKeyframes::parse(
        r#"{"frames": 4, "fps": 2, "interpolation": "smooth",
            "handles": [{"name": "l1", "at": [20, 28]}, {"name": "l2", "at": [20, 52]},
                        {"name": "tip", "at": [140, 40]}],
            "keyframes": [{"time": 0}, {"time": 1.5, "handles": {"tip": [135, 20]}}]}"#,
    )
    .unwrap();
    let outcome =
        morph_sequence(&bar(), "bar", &keys, &MorphOptions::default(), |_, _| {}).unwrap();
    let seq = &outcome.sequence;
    assert_eq!(seq.frames.len(), 4);
    let n = seq.triangulation.vertices.len();
    assert!(seq.frames.iter().all(|f| f.vertices.len() == n));
    assert_eq!(
        seq.frames[0].vertices, seq.triangulation.vertices,
        "frame 0 is at rest"
    );
    let tip = seq.handles[2].vertex as usize;
    let last = &seq.frames[3].vertices[tip];
    assert!((*last - seq.triangulation.vertices[tip] - DVec2::new(-5.0, -20.0)).length() < 1e-2);
    assert!(outcome.rest_iou > 0.99, "{}", outcome.rest_iou);
    for r in &outcome.frames {
        assert!((r.area_ratio - 1.0).abs() < 0.03, "{r:?}");
        assert_eq!(r.flipped_triangles, 0);
    }
    let dir = tempfile::tempdir().unwrap();
    seq.write(dir.path()).unwrap();
    let back = TargetSequence::read(dir.path()).unwrap();
    assert_eq!(&back, seq);
    let png = Mask::read_png(&dir.path().join(&seq.frames[2].mask), 128).unwrap();
    assert_eq!(png, seq.frame_mask(2));
    let targets = seq.targets(&shadow_raster::target::TargetOptions::default());
    assert_eq!(targets.len(), 4);
    assert_eq!(targets[2].mask, png);
    assert_eq!(targets[2].contours.len(), 1, "one outer loop");
    // A frame with a vertex missing is named.
    let mut broken = seq.clone();
    broken.frames[1].vertices.pop();
    broken.write(dir.path()).unwrap();
    let message = TargetSequence::read(dir.path()).unwrap_err().to_string();
    assert!(message.contains("$.frames[1].vertices"), "{message}");
    assert!(message.contains("sequence.json"), "{message}");
}

#[test]
fn handles_off_the_shape_or_on_one_vertex_are_named() {
    let text = r#"{"frames": 2,
        "handles": [{"name": "a", "at": [20, 28]}, {"name": "far", "at": [150, 5]}],
        "keyframes": [{"time": 0}]}"#;
    let keys = HandleKeyframes::parse(text).unwrap();
    let message = morph_sequence(&bar(), "bar", &keys, &MorphOptions::default(), |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(message.contains("$.handles[1] (\"far\")"), "{message}");
    let keys = HandleKeyframes::parse(&text.replace("[150, 5]", "[20.2, 28.1]")).unwrap();
    let message = morph_sequence(&bar(), "bar", &keys, &MorphOptions::default(), |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(message.contains("same mesh vertex"), "{message}");
}

#[test]
fn distortion_of_analytic_maps() {
    let rest = [DVec2::ZERO, DVec2::new(3.0, 0.0), DVec2::new(1.0, 2.0)];
    let map = |f: &dyn Fn(DVec2) -> DVec2| triangle_distortion(rest, rest.map(f));
    let r = DVec2::from_angle(1.1);
    assert!((map(&|p| r.rotate(p) + DVec2::new(5.0, -2.0)) - 1.0).abs() < 1e-12);
    assert!((map(&|p| p * 2.0) - 2.0).abs() < 1e-12);
    assert!((map(&|p| p * 0.25) - 4.0).abs() < 1e-12);
    // Stretch x by 1.5 and squeeze y by 0.8: max(1.5, 1/0.8).
    assert!((map(&|p| DVec2::new(1.5 * p.x, 0.8 * p.y)) - 1.5).abs() < 1e-12);
    assert_eq!(
        map(&|p| DVec2::new(p.x, -p.y)),
        f64::INFINITY,
        "a mirror flips the triangle"
    );
}

#[test]
fn step_one_reproduces_a_similarity_and_step_two_removes_the_scale() {
    let mesh = Triangulation::from_mask(&bar(), &MeshOptions::default()).unwrap();
    let handles = handles_near(&mesh, &[DVec2::new(20.0, 40.0), DVec2::new(140.0, 40.0)]);
    let arap = ArapDeformer::new(&mesh, &handles).unwrap();
    let (scale, rotation, centre) = (1.3, DVec2::from_angle(-0.4), DVec2::new(80.0, 40.0));
    let similar = |p: DVec2| centre + rotation.rotate(p - centre) * scale;
    let targets: Vec<DVec2> = handles.iter().map(|&h| similar(mesh.vertices[h])).collect();
    let step1 = arap.scale_free(&targets).unwrap();
    let off = step1
        .iter()
        .zip(&mesh.vertices)
        .map(|(s, r)| s.distance(similar(*r)))
        .fold(0.0, f64::max);
    assert!(off < 1e-6, "step 1 is the similarity: {off}");
    // Step 2 asks for rest edge lengths: pulling the ends 1.3× apart stretches mostly near
    // the handles, so the mean edge ratio stays well below 1.3.
    let out = arap.deform(&targets).unwrap();
    let before = edge_lengths(&mesh, &mesh.vertices);
    let ratios: Vec<f64> = edge_lengths(&mesh, &out)
        .iter()
        .zip(&before)
        .map(|(a, b)| a / b)
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!(mean < 1.2, "mean edge ratio {mean}");
    assert!(mean > 1.0, "the bar is stretched: {mean}");
}

#[test]
fn barycentric_coordinates_carry_points_between_frames() {
    let keys = HandleKeyframes::parse(
        r#"{"frames": 3, "fps": 1, "interpolation": "linear",
            "handles": [{"name": "l", "at": [20, 40]}, {"name": "r", "at": [140, 40]}],
            "keyframes": [{"time": 0}, {"time": 2, "handles": {"l": [30, 60], "r": [150, 60]}}]}"#,
    )
    .unwrap();
    let seq = morph_sequence(&bar(), "bar", &keys, &MorphOptions::default(), |_, _| {})
        .unwrap()
        .sequence;
    // Both handles translate by (10, 20): the whole bar translates, so does every point.
    let p = DVec2::new(77.3, 33.9);
    let (triangle, w) = seq.locate(0, p).unwrap();
    assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
    let q = seq.point_at(2, triangle, w).unwrap();
    assert!((q - p - DVec2::new(10.0, 20.0)).length() < 1e-2, "{q}");
    let (_, back) = seq.locate(2, q).unwrap();
    assert!(back.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-3));
    assert!(
        seq.locate(0, DVec2::new(5.0, 5.0)).is_none(),
        "outside the shape"
    );
}
