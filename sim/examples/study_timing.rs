//! Times the simulation of the study (participants 1-5 × T1-T5, 640 × 480 renders), first one
//! trial after another (the views of a trial render in parallel), then all trials in parallel:
//! `cargo run --release --example study_timing -- [SEED]`.
//! (Wall-clock time is read here, in the example, never in the library.)

use std::time::Instant;

use guider_sim::{defaults, fingerprint, simulate, Style, Trial};
use rayon::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed: u64 = std::env::args().nth(1).map_or(Ok(7), |a| a.parse())?;
    let world = defaults::warehouse()?;
    let tasks = defaults::tasks()?;
    let pairs: Vec<(u32, usize)> = (1..=5).flat_map(|p| (0..5).map(move |t| (p, t))).collect();
    let one = |&(p, t): &(u32, usize)| -> Result<Trial, guider_sim::SimError> {
        simulate(&world, &tasks[t], &Style::participant(p, seed)?, p, seed)
    };
    println!("{} threads", rayon::current_num_threads());

    let t0 = Instant::now();
    let mut sequential = Vec::new();
    for pair in &pairs {
        let t = Instant::now();
        let trial = one(pair)?;
        println!(
            "P{} {}: {:6.1} s simulated in {:5.2} s",
            trial.participant,
            trial.task,
            trial.end_ns as f64 * 1e-9,
            t.elapsed().as_secs_f64()
        );
        sequential.push(fingerprint(&trial));
    }
    println!(
        "25 trials one after another: {:.2} s",
        t0.elapsed().as_secs_f64()
    );

    let t1 = Instant::now();
    let parallel: Vec<u64> = pairs
        .par_iter()
        .map(|p| one(p).map(|t| fingerprint(&t)))
        .collect::<Result<_, _>>()?;
    println!("25 trials in parallel: {:.2} s", t1.elapsed().as_secs_f64());
    assert_eq!(sequential, parallel, "the same trials either way");
    Ok(())
}
