//! Physiological tremor of the operator's hand as it reaches the TCP through teleoperation: a
//! small oscillation in the 8-12 Hz band (Elble & Koller 1990, "Tremor"), sub-millimetre to
//! millimetre in amplitude at the end effector.
//!
//! Per axis, three sinusoids with frequencies uniform in [f_c − 1.5, f_c + 1.5] ∩ [8, 12] Hz and
//! uniform phases, each of amplitude a = σ √(2/3) (so the sum has RMS σ), all modulated by a slow
//! envelope 1 + 0.3 sin(2π f_m t + φ_m), f_m ∈ [0.2, 0.5] Hz (tremor waxes and wanes).

use crate::seed::Draw;

/// One tremor component.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Component {
    axis: usize,
    amplitude: f64,
    frequency: f64,
    phase: f64,
}

/// A tremor signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Tremor {
    components: Vec<Component>,
    envelope_frequency: f64,
    envelope_phase: f64,
}

impl Tremor {
    /// A tremor of RMS `rms` (m) per axis around `centre` Hz.
    pub fn new(rms: f64, centre: f64, draw: &mut Draw) -> Self {
        let lo = (centre - 1.5).max(8.0);
        let hi = (centre + 1.5).min(12.0).max(lo);
        let amplitude = rms * (2.0f64 / 3.0).sqrt();
        let components = (0..9)
            .map(|i| Component {
                axis: i / 3,
                amplitude,
                frequency: draw.range(lo, hi),
                phase: draw.range(0.0, std::f64::consts::TAU),
            })
            .collect();
        Self {
            components,
            envelope_frequency: draw.range(0.2, 0.5),
            envelope_phase: draw.range(0.0, std::f64::consts::TAU),
        }
    }

    /// The displacement at time `t` (s).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let tau = std::f64::consts::TAU;
        let env = 1.0 + 0.3 * (tau * self.envelope_frequency * t + self.envelope_phase).sin();
        let mut out = [0.0; 3];
        for c in &self.components {
            out[c.axis] += env * c.amplitude * (tau * c.frequency * t + c.phase).sin();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn amplitude_and_band() {
        let tr = Tremor::new(0.0005, 10.0, &mut Draw::new(2));
        let n = 250 * 60;
        let xs: Vec<f64> = (0..n).map(|i| tr.at(i as f64 / 250.0)[0]).collect();
        let rms = (xs.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        // RMS σ times the envelope's RMS √(1 + 0.3²/2) = 1.022; a minute averages the beats.
        assert!((rms / 0.0005 - 1.022).abs() < 0.15, "{rms}");
        let peak = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // Never more than 1.3 · 3 a = 1.3 · 3 · 0.000408 = 1.6 mm.
        assert!(peak <= 1.3 * 3.0 * 0.0005 * (2.0f64 / 3.0).sqrt() + 1e-12);
        // Zero crossings: 2 f per second, f ∈ [8.5, 11.5] Hz.
        let crossings = xs
            .windows(2)
            .filter(|w| w[0].signum() != w[1].signum())
            .count();
        let f = crossings as f64 / 2.0 / 60.0;
        assert!((8.0..=12.0).contains(&f), "{f}");
        assert_eq!(Tremor::new(0.0, 10.0, &mut Draw::new(2)).at(0.3), [0.0; 3]);
    }
}
