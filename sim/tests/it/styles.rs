//! The styles differ where they claim to: mean speed, pause share, heading noise and reaction
//! delay each differ by at least 20 % between the two extreme styles (participant 1, the cautious
//! novice, and participant 5, the confident expert), measured on the simulated trajectories over
//! all five tasks ([`guider_sim::metrics`]), not read from the parameters.

use guider_sim::{defaults, simulate_with, DrivingMeasures, Style};

use crate::common::{small, study, world, SEED};

fn pooled(p: u32) -> DrivingMeasures {
    let mut m = DrivingMeasures::default();
    for t in study().iter().filter(|t| t.participant == p) {
        m.add(t);
    }
    m
}

#[test]
fn extreme_styles_differ_by_at_least_20_percent() {
    let (novice, expert) = (pooled(1), pooled(5));
    let ratio = |a: f64, b: f64| a.max(b) / a.min(b);
    let speed = (novice.mean_speed(), expert.mean_speed());
    let pause = (novice.pause_share(), expert.pause_share());
    let noise = (novice.heading_noise(), expert.heading_noise());
    let delay = (
        novice.mean_reaction_delay().unwrap(),
        expert.mean_reaction_delay().unwrap(),
    );
    eprintln!("speed {speed:?} pause {pause:?} heading noise {noise:?} reaction {delay:?}");
    // The directions the styles claim, and at least 20 % apart.
    assert!(
        speed.1 > speed.0 && ratio(speed.0, speed.1) >= 1.2,
        "{speed:?}"
    );
    assert!(
        pause.0 > pause.1 && ratio(pause.0, pause.1) >= 1.2,
        "{pause:?}"
    );
    assert!(
        noise.0 > noise.1 && ratio(noise.0, noise.1) >= 1.2,
        "{noise:?}"
    );
    assert!(
        delay.0 > delay.1 && ratio(delay.0, delay.1) >= 1.2,
        "{delay:?}"
    );
    // Two cues at rest per participant (T2 and T5 redirect upon arrival).
    assert_eq!(novice.reaction_delays.len(), 2);
    assert_eq!(expert.reaction_delays.len(), 2);
}

#[test]
fn measures_follow_the_cruise_speed_across_all_five_styles() {
    let pop = defaults::population().unwrap();
    let mut pairs: Vec<(f64, f64)> = (1..=5)
        .map(|p| {
            (
                pop.styles[p - 1].nav.cruise_speed,
                pooled(p as u32).mean_speed(),
            )
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Measured speed rises with the configured cruise speed, and stays below it (turns, noise).
    assert!(pairs.windows(2).all(|w| w[1].1 > w[0].1), "{pairs:?}");
    assert!(
        pairs.iter().all(|(c, m)| *m < c * 1.05 && *m > c * 0.7),
        "{pairs:?}"
    );
}

#[test]
fn a_drawn_participant_simulates_within_the_styles_range() {
    let style = Style::participant(9, SEED).unwrap();
    assert_eq!(style.name, "drawn9");
    let t = simulate_with(
        world(),
        &defaults::task("T1").unwrap(),
        &style,
        9,
        SEED,
        &small(),
    )
    .unwrap();
    let m = DrivingMeasures::of(&t);
    let (lo, hi) = (pooled(1).mean_speed(), pooled(5).mean_speed());
    assert!(
        m.mean_speed() > 0.9 * lo && m.mean_speed() < 1.1 * hi,
        "{} not in [{lo}, {hi}]",
        m.mean_speed()
    );
}
