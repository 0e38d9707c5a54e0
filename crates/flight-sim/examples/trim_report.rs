//! Prints the rigid-pose aerodynamics of a creature (mass, wing area and loading, lift, drag and
//! pitching moment about the centre of mass against the angle of attack):
//! `cargo run --release -p flight-sim --example trim_report -- assets/creatures/dragon.json [speed]`.

use flight_sim::{Model, State, aero, trim};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(
        args.next()
            .ok_or("usage: trim_report CREATURE.json [speed]")?,
    );
    let speed: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let model = Model::load(&path)?;
    let q = State::zero(&model).q;
    let mut sim = flight_sim::Simulator::new(model.clone(), flight_sim::SimConfig::default());
    let com = sim.center_of_mass();
    let root = nalgebra::Vector3::new(q[0], q[1], q[2]);
    println!(
        "{}: mass {:.1} kg, shell area {:.2} m², wing loading {:.1} N/m², centre of mass {:.3?} from the root",
        model.name,
        model.mass(),
        trim::wing_area(&model),
        trim::wing_loading(&model),
        (com - root).as_slice()
    );
    println!("speed {speed} m/s; weight {:.0} N", model.mass() * 9.81);
    println!("alpha_deg  lift_N  drag_N  L/D  pitch_Nm  roll_Nm  yaw_Nm");
    for deg in [
        -10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0,
    ] {
        let w = trim::aero_wrench(&model, &q, speed, f64::to_radians(deg), aero::AIR_DENSITY);
        println!(
            "{deg:9.1} {:7.0} {:7.0} {:4.2} {:9.1} {:8.2} {:7.2}",
            w.lift,
            w.drag,
            w.lift / w.drag,
            w.pitch,
            w.roll,
            w.yaw
        );
    }
    for v in [6.0, 8.0, 10.0, 12.0, 15.0] {
        match trim::lift_equals_weight_alpha(&model, &q, v) {
            Some(a) => {
                let w = trim::aero_wrench(&model, &q, v, a, aero::AIR_DENSITY);
                println!(
                    "{v:5.1} m/s: lift = weight at alpha {:.1}°, drag {:.0} N, pitch {:.1} N·m",
                    a.to_degrees(),
                    w.drag,
                    w.pitch
                );
            }
            None => println!("{v:5.1} m/s: lift < weight up to 45°"),
        }
    }
    Ok(())
}
