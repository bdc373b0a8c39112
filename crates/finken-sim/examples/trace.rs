//! Prints a copter's pose, attitude, set-point and sonar values over time, for looking at
//! what a scenario does step by step:
//! `cargo run --release -p finken-sim --example trace -- SCENARIO [COPTER] [EVERY_S] [UNTIL_S]`.

use finken_sim::{Simulation, builtin};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("real-1", String::as_str);
    let copter: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0);
    let every: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(0.5);
    let until: f64 = args
        .get(4)
        .and_then(|a| a.parse().ok())
        .unwrap_or(f64::INFINITY);
    let resolved = match builtin::load(name) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let mut sim = match Simulation::new(resolved) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let total = sim.total_steps();
    let mut next = 0.0;
    println!(
        "     t      x      y      z   roll  pitch    yaw  sp_roll sp_pitch  front  right   back   left"
    );
    while sim.steps() < total && sim.time_s() <= until {
        sim.step();
        if sim.time_s() + 1e-9 >= next {
            next += every;
            let p = sim.pose(copter);
            let c = &sim.copters[copter];
            let [r, pi, y] = c.imu_output()[0];
            let sp = c.onboard.setpoint();
            let f = c.onboard.filtered_readings().values;
            println!(
                "{:6.2} {:6.2} {:6.2} {:6.2} {:6.1} {:6.1} {:6.1} {:8.1} {:8.1} {:6.2} {:6.2} {:6.2} {:6.2}{}",
                sim.time_s(),
                p.translation.x,
                p.translation.y,
                p.translation.z,
                r.to_degrees(),
                pi.to_degrees(),
                y.to_degrees(),
                sp.roll.to_degrees(),
                sp.pitch.to_degrees(),
                f[0],
                f[1],
                f[2],
                f[3],
                c.crash.map_or(String::new(), |k| format!(
                    "  crashed: {}",
                    k.cause.describe()
                ))
            );
        }
    }
}
