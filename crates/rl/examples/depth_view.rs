//! Writes the synthetic depth image (thesis Fig. 5.13) a creature at 10 m sees of ten random
//! spherical obstacles ahead and the floor: `cargo run --release -p rl --example depth_view -- OUT.png [SEED]`.

use flight_sim::contact::Sphere;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rl::vision::DepthCamera;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args.next().ok_or("usage: depth_view OUT.png [SEED]")?;
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let obstacles: Vec<Sphere> = (0..10)
        .map(|_| Sphere {
            center: Vector3::new(
                rng.random_range(4.0..25.0),
                rng.random_range(4.0..16.0),
                rng.random_range(-10.0..10.0),
            ),
            radius: rng.random_range(0.5..2.5),
        })
        .collect();
    let cam = DepthCamera::creature_eye();
    let pitch_down = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -0.15);
    let img = cam.render(
        (&pitch_down, &Vector3::new(0.0, 10.0, 0.0)),
        &obstacles,
        Some(0.0),
    );
    let pic = image::imageops::resize(
        &cam.picture(&img),
        256,
        256,
        image::imageops::FilterType::Nearest,
    );
    skeleton::atomic::write_png_atomic(std::path::Path::new(&out), &pic)?;
    println!(
        "{out}: {}×{} depth image of {} obstacles",
        cam.width,
        cam.height,
        obstacles.len()
    );
    Ok(())
}
