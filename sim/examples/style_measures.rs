//! Prints the driving measures of participants 1-5 pooled over T1-T5 for a few seeds:
//! `cargo run --release --example style_measures -- [SEED ...]`.

use guider_sim::{defaults, simulate_with, DrivingMeasures, SimConfig, Style};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seeds: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let seeds = if seeds.is_empty() {
        vec![1, 2, 3]
    } else {
        seeds
    };
    let world = defaults::warehouse()?;
    let tasks = defaults::tasks()?;
    let cfg = SimConfig {
        image_downscale: 8,
        ..SimConfig::default()
    };
    for seed in seeds {
        println!("seed {seed}");
        for p in 1..=5 {
            let style = Style::participant(p, seed)?;
            let mut m = DrivingMeasures::default();
            for task in &tasks {
                m.add(&simulate_with(&world, task, &style, p, seed, &cfg)?);
            }
            println!(
                "  P{p} {:9}: speed {:.3} m/s, pause share {:.3}, heading noise {:.4} rad/s, reaction {:.2} s",
                style.name,
                m.mean_speed(),
                m.pause_share(),
                m.heading_noise(),
                m.mean_reaction_delay().unwrap_or(f64::NAN)
            );
        }
    }
    Ok(())
}
