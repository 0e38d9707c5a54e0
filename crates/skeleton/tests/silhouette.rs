//! Silhouettes of the skinned body against the reference PNGs, plus rasteriser basics.

use glam::{DQuat, DVec2, Vec3};
use skeleton::data::{test_assets_dir, workspace_root};
use skeleton::mesh::{SkinnedMesh, load_gltf};
use skeleton::silhouette::{
    Bitmap, Coverage, Framing, View, iou, render_silhouette, render_silhouette_with,
};
use skeleton::skinning::skin_pose;

fn body() -> SkinnedMesh {
    load_gltf(&workspace_root().join("assets/body/makehuman_cmu_mb.glb")).unwrap()
}

fn reference(name: &str) -> Bitmap {
    Bitmap::read_png(&test_assets_dir().join("body").join(name)).unwrap()
}

/// LeftArm rotated by `deg` and RightArm by `-deg` about the local Z axis.
fn arms_raised(mesh: &SkinnedMesh, deg: f64) -> Vec<Vec3> {
    let mut pose = mesh.rest_pose.clone();
    let left = mesh.skeleton.find("LeftArm").unwrap();
    let right = mesh.skeleton.find("RightArm").unwrap();
    pose.rotations[left] *= DQuat::from_rotation_z(deg.to_radians());
    pose.rotations[right] *= DQuat::from_rotation_z(-deg.to_radians());
    skin_pose(mesh, &pose)
}

#[test]
fn rest_silhouette_matches_reference() {
    let mesh = body();
    let positions = skin_pose(&mesh, &mesh.rest_pose);
    let ours = render_silhouette(
        &positions,
        &mesh.indices,
        View::Front,
        512,
        Framing::body(512),
    );
    let theirs = reference("makehuman_cmu_mb_front_rest_silhouette.png");
    let score = iou(&ours, &theirs);
    eprintln!("rest IoU {score:.5}");
    assert!(score >= 0.99, "rest IoU {score}");
    assert_eq!(ours.foreground_bounds(), Some((128, 51, 383, 477)));
}

#[test]
fn raised_arms_silhouette_matches_reference_with_positive_left_angle() {
    let mesh = body();
    let theirs = reference("makehuman_cmu_mb_front_armsraised40_silhouette.png");
    let render =
        |p: &[Vec3]| render_silhouette(p, &mesh.indices, View::Front, 512, Framing::body(512));
    let plus = iou(&render(&arms_raised(&mesh, 40.0)), &theirs);
    let minus = iou(&render(&arms_raised(&mesh, -40.0)), &theirs);
    eprintln!("arms IoU: LeftArm +40° {plus:.5}, LeftArm −40° {minus:.5}");
    assert!(plus >= 0.99, "arms IoU {plus}");
    assert!(minus < 0.9, "the opposite sign must not match: {minus}");
}

#[test]
fn centre_coverage_is_close_but_thinner() {
    let mesh = body();
    let positions = skin_pose(&mesh, &mesh.rest_pose);
    let f = Framing::body(512);
    let reference_rule = render_silhouette(&positions, &mesh.indices, View::Front, 512, f);
    let centre = render_silhouette_with(
        &positions,
        &mesh.indices,
        View::Front,
        512,
        f,
        Coverage::Centre,
    );
    let score = iou(&centre, &reference_rule);
    assert!(score > 0.95 && score < 1.0, "{score}");
}

#[test]
fn square_covers_expected_pixels_with_either_winding() {
    // A 1 m square centred on the origin at 10 px/m in a 20×20 image: pixels 5..15.
    let f = Framing {
        centre: DVec2::ZERO,
        pixels_per_metre: 10.0,
    };
    let p = [
        Vec3::new(-0.5, -0.5, 0.0),
        Vec3::new(0.5, -0.5, 0.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(-0.5, 0.5, 0.0),
    ];
    for coverage in [Coverage::Reference, Coverage::Centre] {
        let ccw = render_silhouette_with(&p, &[0, 1, 2, 0, 2, 3], View::Front, 20, f, coverage);
        let cw = render_silhouette_with(&p, &[0, 2, 1, 0, 3, 2], View::Front, 20, f, coverage);
        assert_eq!(ccw, cw);
        let n = ccw.count();
        assert!((100..=121).contains(&n), "{coverage:?}: {n}");
        assert!(ccw.get(10, 10) && !ccw.get(2, 2) && !ccw.get(17, 10));
    }
    // Out-of-range indices are skipped, not a panic.
    assert_eq!(
        render_silhouette(&p, &[0, 1, 9], View::Front, 20, f).count(),
        0
    );
}

#[test]
fn views_project_right_handed() {
    let p = Vec3::new(1.0, 2.0, 3.0);
    assert_eq!(View::Front.project(p), DVec2::new(1.0, 2.0));
    assert_eq!(View::Side.project(p), DVec2::new(-3.0, 2.0));
    assert_eq!(View::Top.project(p), DVec2::new(1.0, -3.0));
}

#[test]
fn fit_centres_and_scales_the_box() {
    let f = Framing::fit((DVec2::new(-1.0, 0.0), DVec2::new(1.0, 4.0)), 100, 0.1);
    assert_eq!(f.centre, DVec2::new(0.0, 2.0));
    assert!((f.pixels_per_metre - 20.0).abs() < 1e-12);
    let top = f.to_pixel(DVec2::new(0.0, 4.0), 100, 100);
    assert!((top.y - 10.5).abs() < 1e-12, "{top}");
}

#[test]
fn png_round_trip_and_iou() {
    let mut a = Bitmap::new(8, 4);
    a.set(1, 1, true);
    a.set(7, 3, true);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.png");
    a.write_png(&path).unwrap();
    assert_eq!(Bitmap::read_png(&path).unwrap(), a);
    let mut b = a.clone();
    b.set(2, 2, true);
    assert!((iou(&a, &b) - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(iou(&a, &Bitmap::new(4, 4)), 0.0);
    assert!(Bitmap::read_png(&dir.path().join("missing.png")).is_err());
}
