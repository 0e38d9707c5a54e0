//! BVH + body loading (`formats` feature): CMU 02_05 on the MakeHuman body.

use skeleton::data::{test_assets_dir, workspace_root};

#[test]
fn cmu_02_05_plays_on_the_body() {
    let motion = test_assets_dir().join("mocap/cmu/02_05.bvh");
    let body = workspace_root().join("assets/body/makehuman_cmu_mb.glb");
    let scene = viewer::load::load_scene(&motion, &body).unwrap();
    let bvh = skeleton::bvh::read_bvh(&motion, &Default::default()).unwrap();
    assert_eq!(scene.frames(), bvh.motion.frame_count());
    assert!((scene.frame_time() - bvh.motion.frame_time).abs() < 1e-12);
    for frame in [0, scene.frames() / 2, scene.frames() - 1] {
        let v = scene.skinned_vertices(frame);
        assert_eq!(v.len(), 13_380);
        assert!(v.iter().all(|p| p.is_finite()));
        let (lo, hi) = v
            .iter()
            .fold((v[0], v[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let height = hi.y - lo.y;
        assert!(
            height > 1.0 && height < 2.2,
            "frame {frame}: body height {height} m"
        );
        assert_eq!(scene.joint_positions(frame).len(), scene.bones().len() + 1);
    }
    assert!(scene.indices().iter().all(|&i| (i as usize) < 13_380));
}
