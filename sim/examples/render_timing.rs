//! Times the renderer on a scan view of each region (640 × 480, one thread), and one trial's
//! simulation without the renders' cost (80 × 60 images):
//! `cargo run --release --example render_timing`.
//! (Wall-clock time is read here, in the example, never in the library.)

use std::time::Instant;

use guider_render::{render, visible_centroids, Camera};
use guider_sim::{defaults, scan, simulate_with, SimConfig, Style};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let world = defaults::warehouse()?;
    let cfg = SimConfig::default();
    let poses = scan::view_poses(&world)?;
    for (i, r) in world.regions().iter().enumerate() {
        let base = r.approach.to_pose();
        let scene = world.scene(i);
        let mut times = Vec::new();
        for (v, p) in poses.iter().enumerate() {
            let cam = Camera {
                intrinsics: scan::intrinsics(&cfg),
                pose: base * p,
            };
            let t = Instant::now();
            render(scene, &cam, &world.spec().scan.noise, v as u64)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let cam = Camera {
            intrinsics: scan::intrinsics(&cfg),
            pose: base * poses[0],
        };
        let t = Instant::now();
        visible_centroids(scene, &cam)?;
        let c = t.elapsed().as_secs_f64() * 1e3;
        println!(
            "{}: {} objects, renders {:?} ms, centroids {:.0} ms",
            r.name,
            scene.objects.len(),
            times.iter().map(|x| x.round()).collect::<Vec<_>>(),
            c
        );
    }
    let small = SimConfig {
        image_downscale: 8,
        ..SimConfig::default()
    };
    let tasks = defaults::tasks()?;
    let t = Instant::now();
    for p in 1..=5 {
        for task in &tasks {
            simulate_with(&world, task, &Style::participant(p, 7)?, p, 7, &small)?;
        }
    }
    println!(
        "25 trials with 80 x 60 images (driving, reaching, planning): {:.2} s",
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
