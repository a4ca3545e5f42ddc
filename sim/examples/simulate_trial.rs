//! Simulates one trial and prints its timeline:
//! `cargo run --release --example simulate_trial -- [PARTICIPANT] [TASK] [SEED] [DOWNSCALE]`
//! (defaults 1, T1, 7, 1).

use guider_sim::{defaults, simulate_with, DrivingMeasures, SimConfig, Style};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let participant: u32 = args.first().map_or(Ok(1), |a| a.parse())?;
    let task_name = args.get(1).map_or("T1", |s| s.as_str());
    let seed: u64 = args.get(2).map_or(Ok(7), |a| a.parse())?;
    let downscale: u32 = args.get(3).map_or(Ok(1), |a| a.parse())?;
    let world = defaults::warehouse()?;
    let task = defaults::task(task_name)?;
    let style = Style::participant(participant, seed)?;
    let cfg = SimConfig {
        image_downscale: downscale,
        ..SimConfig::default()
    };
    let trial = simulate_with(&world, &task, &style, participant, seed, &cfg)?;
    println!(
        "participant {} ({}), task {}, {:.1} s, {} odometry and {} TCP samples, {} views",
        trial.participant,
        trial.style,
        trial.task,
        trial.end_ns as f64 * 1e-9,
        trial.odom.len(),
        trial.tcp.len(),
        trial.scan.len()
    );
    for e in &trial.events {
        println!(
            "  {:8.2} s  {:14} {}",
            e.t_ns as f64 * 1e-9,
            e.name,
            e.detail
        );
    }
    for c in &trial.truth {
        println!(
            "  truth from {:8.2} s: {} {:?}",
            c.t_ns as f64 * 1e-9,
            c.region,
            c.object
        );
    }
    for o in &trial.objects {
        println!(
            "  object {:16} feasible {:5} width {:.3} m, {:6} px, centroid {:?}",
            o.name, o.feasible, o.min_width, o.visible_pixels, o.centroid_map
        );
    }
    let m = DrivingMeasures::of(&trial);
    println!(
        "  mean speed {:.3} m/s, pause share {:.3}, heading noise {:.4} rad/s, reaction delays {:?}",
        m.mean_speed(),
        m.pause_share(),
        m.heading_noise(),
        m.reaction_delays
    );
    Ok(())
}
