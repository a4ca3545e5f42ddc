//! Simulated operators (paper §"Experimental Tasks": five participants drove the base and the arm
//! with a gamepad): the parameters of a participant's style, the five built-in styles, and the
//! population from which participants beyond the fifth are drawn.
//!
//! A style has a navigation part (cruise speed, accelerations, a correlated heading-rate noise,
//! reaction delay to a cue, look-around pauses, overshoot at the stop, route preferences) and an
//! arm part (reach speed, primary-movement undershoot and scatter, tremor, hesitations). Every
//! field is required in a style file; its unit and valid range are given below (and in
//! `docs/simulation.md`).
//!
//! Participant k ≥ 1 of a population of n styles is style k for k ≤ n; beyond, a random convex
//! combination of all n styles, field by field, with Dirichlet(1, …, 1) weights drawn from the
//! stream of (seed, k): the drawn operators fill the convex hull of the styles, so every drawn
//! value lies between the styles' extremes and drawn operators keep the styles' correlations
//! (fast drivers are also the less hesitant ones, when the styles say so).

use std::collections::BTreeSet;

use guider_core::Range;
use serde::Deserialize;

use crate::error::{check, parse_toml, SimError};
use crate::seed::{fnv1a, mix, Draw};

const FILE: &str = "operators";

macro_rules! style_part {
    (
        $(#[$sdoc:meta])*
        $name:ident {
            $(
                $(#[$doc:meta])*
                $field:ident : $lo:literal $loc:literal , $hi:literal $hic:literal ;
            )*
        }
    ) => {
        $(#[$sdoc])*
        #[derive(Debug, Clone, PartialEq, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $( $(#[$doc])* pub $field: f64, )*
        }

        impl $name {
            /// The keys with their valid ranges (`"[" / "("` closedness).
            pub const KEYS: &'static [(&'static str, f64, bool, f64, bool)] = &[
                $( (stringify!($field), $lo, $loc, $hi, $hic), )*
            ];

            /// Checks every key's range; the error names `prefix.key`.
            pub fn validate(&self, file: &str, prefix: &str) -> Result<(), SimError> {
                $(
                    check(
                        file,
                        format!("{prefix}.{}", stringify!($field)),
                        self.$field,
                        Range::new($lo, $loc, $hi, $hic),
                    )?;
                )*
                Ok(())
            }

            /// The field-by-field weighted sum Σ wᵢ partᵢ (weights summing to 1).
            fn mixed(parts: &[&Self], w: &[f64]) -> Self {
                Self {
                    $( $field: parts.iter().zip(w).map(|(p, w)| p.$field * w).sum(), )*
                }
            }
        }
    };
}

style_part! {
    /// How a participant drives the base (`[styles.nav]`). All fields required.
    NavStyle {
        /// Cruise speed v_c on open stretches (m/s); range (0, 1.5].
        cruise_speed: 0.0 false, 1.5 true;
        /// Largest forward acceleration (m/s²); range (0, 3].
        accel: 0.0 false, 3.0 true;
        /// Braking deceleration the operator plans stops with (m/s²); range (0, 3].
        decel: 0.0 false, 3.0 true;
        /// Largest yaw rate commanded (rad/s); range (0, 3].
        turn_rate: 0.0 false, 3.0 true;
        /// Largest yaw acceleration (rad/s²); range (0, 10].
        angular_accel: 0.0 false, 10.0 true;
        /// Pure-pursuit lookahead distance L_d (m); range [0.3, 5].
        lookahead: 0.3 true, 5.0 true;
        /// σ_ω: stationary standard deviation of the Ornstein-Uhlenbeck heading-rate noise
        /// (rad/s); range [0, 1].
        heading_noise: 0.0 true, 1.0 true;
        /// τ_ω: correlation time of the heading-rate noise (s); range [0.05, 10].
        heading_noise_tau: 0.05 true, 10.0 true;
        /// σ_v: stationary standard deviation of the relative cruise-speed fluctuation (1);
        /// range [0, 0.5].
        speed_noise: 0.0 true, 0.5 true;
        /// τ_v: correlation time of the speed fluctuation (s); range [0.05, 30].
        speed_noise_tau: 0.05 true, 30.0 true;
        /// Median reaction delay from a cue to the change of plan (s); range [0, 10].
        reaction_delay: 0.0 true, 10.0 true;
        /// Log-normal spread (σ of ln delay) of the reaction delay (1); range [0, 1].
        reaction_spread: 0.0 true, 1.0 true;
        /// Rate of look-around pauses while cruising (1/min); range [0, 30].
        pause_rate: 0.0 true, 30.0 true;
        /// Median duration of a look-around pause after stopping (s); range [0.2, 30].
        pause_duration: 0.2 true, 30.0 true;
        /// Amplitude of the yaw sweep during a look-around pause (rad); range [0, 1.6].
        look_around: 0.0 true, 1.6 true;
        /// Median overshoot past the stopping point before correcting back (m); range [0, 0.5].
        overshoot: 0.0 true, 0.5 true;
        /// Position error at which the operator is satisfied with the final alignment (m);
        /// range [0.01, 0.2].
        dock_tolerance: 0.01 true, 0.2 true;
        /// Largest speed of the final alignment nudges (m/s); range (0, 0.5].
        dock_speed: 0.0 false, 0.5 true;
        /// w_c: planner weight of the clearance preference (1); range [0, 50].
        clearance_weight: 0.0 true, 50.0 true;
        /// c*: clearance above which the operator is indifferent (m); range (0, 5].
        preferred_clearance: 0.0 false, 5.0 true;
        /// Height of the random route-preference field ρ (1, relative path cost); range [0, 3].
        route_noise: 0.0 true, 3.0 true;
        /// Time before the operator starts driving (s); range [0, 30].
        start_delay: 0.0 true, 30.0 true;
        /// Time from arrival to pressing the scan button (s); range [0, 30].
        scan_delay: 0.0 true, 30.0 true;
    }
}

style_part! {
    /// How a participant moves the arm (`[styles.arm]`). All fields required.
    ArmStyle {
        /// Mean TCP speed of a primary reach sub-movement (m/s; the peak is 1.875 × this);
        /// range (0, 1].
        speed: 0.0 false, 1.0 true;
        /// Mean fraction of the distance by which the primary sub-movement falls short (1);
        /// range [0, 0.5].
        undershoot: 0.0 true, 0.5 true;
        /// Standard deviation of the primary sub-movement's end point per axis (m);
        /// range [0, 0.05].
        endpoint_noise: 0.0 true, 0.05 true;
        /// Standard deviation of the final position error per axis (m; clipped at 2 σ per axis
        /// and 14 mm in norm);
        /// range [0, 0.006].
        final_error: 0.0 true, 0.006 true;
        /// RMS amplitude of physiological tremor per axis (m; reaches the TCP only with the
        /// world's `robot.arm_mode = "hand"`); range [0, 0.001].
        tremor_rms: 0.0 true, 0.001 true;
        /// Centre frequency of the tremor (Hz); range [8, 12].
        tremor_frequency: 8.0 true, 12.0 true;
        /// Median hesitation before a reach starts (s); range [0, 10].
        hesitation: 0.0 true, 10.0 true;
        /// Probability that a primary reach stops half way for a hesitation (1); range [0, 1].
        hesitation_split: 0.0 true, 1.0 true;
        /// Median dwell above the object before the descent (s); range [0, 10].
        dwell: 0.0 true, 10.0 true;
        /// Height of the pre-grasp point above the grasp point (m); range [0.03, 0.3].
        approach_height: 0.03 true, 0.3 true;
        /// Median time spent trying an object before a cue that waits for the reach's end (s);
        /// range [0, 10].
        attempt_time: 0.0 true, 10.0 true;
    }
}

/// A participant's style.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Style {
    /// Name (e.g. `cautious`). Required, non-empty.
    pub name: String,
    /// Free text. Default empty.
    #[serde(default)]
    pub description: String,
    /// Driving.
    pub nav: NavStyle,
    /// Reaching.
    pub arm: ArmStyle,
}

impl Style {
    /// Parses and validates one style (a file with `name`, `[nav]` and `[arm]`).
    pub fn from_toml_str(text: &str) -> Result<Style, SimError> {
        let s: Style = parse_toml("style", text)?;
        s.validate("style", "")?;
        Ok(s)
    }

    /// Checks every field; keys are prefixed with `prefix` (e.g. `styles[2]`).
    pub fn validate(&self, file: &str, prefix: &str) -> Result<(), SimError> {
        let dot = if prefix.is_empty() { "" } else { "." };
        if self.name.trim().is_empty() {
            return Err(SimError::invalid(
                file,
                format!("{prefix}{dot}name"),
                "must not be empty",
            ));
        }
        self.nav.validate(file, &format!("{prefix}{dot}nav"))?;
        self.arm.validate(file, &format!("{prefix}{dot}arm"))
    }

    /// Participant `k` (numbered from 1) of the built-in population under study seed `seed`:
    /// one of the five styles for k ≤ 5, a seeded draw spanning them beyond.
    pub fn participant(k: u32, seed: u64) -> Result<Style, SimError> {
        crate::defaults::population()?.participant(k, seed)
    }
}

/// A set of styles (the operators file: `[[styles]]` tables).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Population {
    /// The styles; participant k ≤ n is `styles[k − 1]`. Required; 1 to 64 styles with unique
    /// names.
    pub styles: Vec<Style>,
}

impl Population {
    /// Parses and validates an operators file.
    pub fn from_toml_str(text: &str) -> Result<Population, SimError> {
        let p: Population = parse_toml(FILE, text)?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every style and that names are unique.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.styles.is_empty() || self.styles.len() > 64 {
            return Err(SimError::invalid(
                FILE,
                "styles",
                format!("{} styles given, expected 1 to 64", self.styles.len()),
            ));
        }
        let mut names = BTreeSet::new();
        for (i, s) in self.styles.iter().enumerate() {
            s.validate(FILE, &format!("styles[{i}]"))?;
            if !names.insert(s.name.as_str()) {
                return Err(SimError::invalid(
                    FILE,
                    format!("styles[{i}].name"),
                    format!("style `{}` is listed twice", s.name),
                ));
            }
        }
        Ok(())
    }

    /// Participant `k` (from 1): `styles[k − 1]` for k ≤ n, else a convex combination of all
    /// styles with Dirichlet(1, …, 1) weights from the stream of (seed, k), named `drawn<k>`.
    pub fn participant(&self, k: u32, seed: u64) -> Result<Style, SimError> {
        if k == 0 {
            return Err(SimError::invalid(
                FILE,
                "participant",
                "participants are numbered from 1",
            ));
        }
        let n = self.styles.len();
        if (k as usize) <= n {
            return Ok(self.styles[k as usize - 1].clone());
        }
        let mut draw = Draw::new(mix(mix(seed, k as u64), fnv1a("operator.population")));
        let raw: Vec<f64> = (0..n).map(|_| draw.exponential(1.0).max(1e-12)).collect();
        let total: f64 = raw.iter().sum();
        let w: Vec<f64> = raw.iter().map(|x| x / total).collect();
        let navs: Vec<&NavStyle> = self.styles.iter().map(|s| &s.nav).collect();
        let arms: Vec<&ArmStyle> = self.styles.iter().map(|s| &s.arm).collect();
        Ok(Style {
            name: format!("drawn{k}"),
            description: format!(
                "participant {k} drawn with weights {:?} over {:?}",
                w.iter()
                    .map(|x| (x * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                self.styles
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
            ),
            nav: NavStyle::mixed(&navs, &w),
            arm: ArmStyle::mixed(&arms, &w),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drawn_participants_lie_between_the_styles_and_are_seeded() {
        let pop = crate::defaults::population().unwrap();
        assert_eq!(pop.styles.len(), 5);
        assert_eq!(pop.participant(3, 1).unwrap(), pop.styles[2]);
        assert!(pop.participant(0, 1).is_err());
        let a = pop.participant(17, 9).unwrap();
        assert_eq!(a, pop.participant(17, 9).unwrap());
        assert_ne!(a, pop.participant(17, 10).unwrap());
        assert_ne!(a, pop.participant(18, 9).unwrap());
        assert_eq!(a.name, "drawn17");
        a.validate("test", "").unwrap();
        for k in 6..40 {
            let s = pop.participant(k, 3).unwrap();
            let lo = pop
                .styles
                .iter()
                .map(|s| s.nav.cruise_speed)
                .fold(f64::MAX, f64::min);
            let hi = pop
                .styles
                .iter()
                .map(|s| s.nav.cruise_speed)
                .fold(f64::MIN, f64::max);
            assert!(s.nav.cruise_speed >= lo - 1e-12 && s.nav.cruise_speed <= hi + 1e-12);
            let lo = pop
                .styles
                .iter()
                .map(|s| s.arm.tremor_rms)
                .fold(f64::MAX, f64::min);
            let hi = pop
                .styles
                .iter()
                .map(|s| s.arm.tremor_rms)
                .fold(f64::MIN, f64::max);
            assert!(s.arm.tremor_rms >= lo - 1e-15 && s.arm.tremor_rms <= hi + 1e-15);
        }
        // Over many draws the mean weight of each style is 1/n: the drawn cruise speeds average
        // the styles' mean (standard error of 400 draws ≈ 0.005 m/s).
        let mean: f64 = (6..406)
            .map(|k| pop.participant(k, 3).unwrap().nav.cruise_speed)
            .sum::<f64>()
            / 400.0;
        let styles_mean = pop.styles.iter().map(|s| s.nav.cruise_speed).sum::<f64>() / 5.0;
        assert!((mean - styles_mean).abs() < 0.02, "{mean} vs {styles_mean}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let text =
            crate::defaults::OPERATORS_TOML.replacen("cruise_speed = 0.", "cruise_speed = 7.", 1);
        let e = Population::from_toml_str(&text).unwrap_err();
        assert_eq!(e.key(), Some("styles[0].nav.cruise_speed"), "{e}");
        let text = crate::defaults::OPERATORS_TOML.replacen("tremor_rms", "tremor_rmss", 1);
        let e = Population::from_toml_str(&text).unwrap_err();
        assert!(e.to_string().contains("tremor_rmss"), "{e}");
        assert_eq!(NavStyle::KEYS.len(), 23);
        assert_eq!(ArmStyle::KEYS.len(), 11);
    }
}
