//! RealSense-like depth noise (paper §"Plane Removal and Clustering": the RANSAC threshold of
//! 8.5 mm and the 5 mm cut "match the simulated RealSense depth noise at 1 m"; the paper gives no
//! noise model, so this one is an assumption, documented here).
//!
//! Model, per pixel with a true optical-frame depth z (m):
//! - **range**: no reading (0) when z > `max_range` or the quantised depth leaves 1..=65 535 mm;
//! - **edge dropout**: with probability `dropout_edge`, no reading on the far side of a depth
//!   discontinuity, i.e. where some pixel within `edge_width` px (Chebyshev distance) is nearer by
//!   more than `edge_jump` — the stereo occlusion shadow a structured-light/stereo camera leaves on
//!   the background beside an object's silhouette;
//! - **Gaussian error** along the optical axis, σ(z) = σ₁ · z² with z in metres and σ₁ =
//!   `sigma_at_1m` (stereo depth RMS error grows with the square of the distance: Intel's
//!   "Tuning depth cameras for best performance", RMS = z² · subpixel / (f · baseline));
//! - quantisation to whole millimetres (round half away from zero).
//!
//! Randomness: pixel i reads its own fixed words (6i..6i + 6) of the `ChaCha8Rng::seed_from_u64(seed)`
//! stream, so a pixel's noise depends only on (seed, i), never on the order or number of threads
//! rendering.

use guider_core::{ParamError, ParamSpec, Range};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::Deserialize;

/// Depth-noise parameters (a config table).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthNoise {
    /// σ₁ (m): standard deviation of the depth error at z = 1 m; σ(z) = σ₁ z². Default 0.001,
    /// range [0, 0.1].
    pub sigma_at_1m: f64,
    /// Probability (1) that a pixel on the far side of a depth discontinuity has no reading.
    /// Default 0.5, range [0, 1].
    pub dropout_edge: f64,
    /// Depth jump (m) that makes a discontinuity. Default 0.02, range (0, 10].
    pub edge_jump: f64,
    /// Width (px) of the band beside a discontinuity where dropout may happen. Default 2,
    /// range [1, 8].
    pub edge_width: u32,
    /// Farthest depth (m) with a reading. Default 10.0, range (0, 65.535].
    pub max_range: f64,
}

impl Default for DepthNoise {
    fn default() -> Self {
        Self::d435i()
    }
}

/// The keys of [`DepthNoise`].
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        key: "sigma_at_1m",
        symbol: "σ₁",
        unit: "m",
        default: "0.001",
        range: "[0, 0.1]",
        doc: "depth error standard deviation at 1 m; sigma(z) = sigma_at_1m * z^2",
    },
    ParamSpec {
        key: "dropout_edge",
        symbol: "-",
        unit: "1",
        default: "0.5",
        range: "[0, 1]",
        doc: "probability of no reading on the far side of a depth discontinuity",
    },
    ParamSpec {
        key: "edge_jump",
        symbol: "-",
        unit: "m",
        default: "0.02",
        range: "(0, 10]",
        doc: "depth jump between nearby pixels that counts as a discontinuity",
    },
    ParamSpec {
        key: "edge_width",
        symbol: "-",
        unit: "px",
        default: "2",
        range: "[1, 8]",
        doc: "width of the dropout band beside a discontinuity",
    },
    ParamSpec {
        key: "max_range",
        symbol: "-",
        unit: "m",
        default: "10.0",
        range: "(0, 65.535]",
        doc: "farthest depth with a reading",
    },
];

impl DepthNoise {
    /// No noise, no dropout, range 65.535 m (the largest depth a u16 in mm holds).
    pub fn none() -> Self {
        Self {
            sigma_at_1m: 0.0,
            dropout_edge: 0.0,
            edge_jump: 0.02,
            edge_width: 1,
            max_range: 65.535,
        }
    }

    /// D435i-like noise: σ(1 m) = 1 mm (so 4 mm at 2 m), half the pixels of a 2 px band beside
    /// depth edges missing, readings up to 10 m.
    ///
    /// Source and assumption: Intel's RMS formula z² · subpixel / (f · baseline) with the D435i's
    /// 50 mm baseline and f ≈ 640 px (1280 × 720 depth) gives 1 mm at 1 m for a subpixel accuracy
    /// of ≈ 0.03 (well-textured, simulated scenes; Intel quotes 0.05–0.1 for real ones, i.e.
    /// 1.5–3 mm), which is also the noise level at which the paper's 8.5 mm RANSAC threshold is
    /// a comfortable multiple of σ. 10 m is Intel's stated maximum range.
    pub fn d435i() -> Self {
        Self {
            sigma_at_1m: 0.001,
            dropout_edge: 0.5,
            edge_jump: 0.02,
            edge_width: 2,
            max_range: 10.0,
        }
    }

    /// Checks every key's range (NaN fails).
    pub fn validate(&self) -> Result<(), ParamError> {
        Range::new(0.0, true, 0.1, true).check("sigma_at_1m", self.sigma_at_1m)?;
        Range::UNIT.check("dropout_edge", self.dropout_edge)?;
        Range::new(0.0, false, 10.0, true).check("edge_jump", self.edge_jump)?;
        Range::new(1.0, true, 8.0, true).check("edge_width", self.edge_width as f64)?;
        Range::new(0.0, false, 65.535, true).check("max_range", self.max_range)
    }

    /// σ(z) = σ₁ z² (m) for a depth z (m).
    #[inline]
    pub fn sigma(&self, z: f64) -> f64 {
        self.sigma_at_1m * z * z
    }
}

/// The random draws of one pixel: a uniform in [0, 1) for dropout and a standard normal.
pub(crate) struct PixelDraws {
    pub(crate) dropout: f64,
    pub(crate) normal: f64,
}

/// 32-bit words of the ChaCha8 stream that one pixel consumes (three u64 draws).
const WORDS_PER_PIXEL: u128 = 6;

/// The pixels' random draws in pixel order: pixel i always reads words 6i..6i + 6 of the stream of
/// `ChaCha8Rng::seed_from_u64(seed)`, whether it needs them or not, so its draws depend on
/// (seed, i) only and a row (or any range of pixels) can start anywhere with [`PixelStream::at`].
pub(crate) struct PixelStream {
    rng: ChaCha8Rng,
}

/// A uniform in [0, 1) from the top 53 bits.
#[inline]
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl PixelStream {
    /// The stream positioned at pixel `first`.
    pub(crate) fn at(seed: u64, first: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_word_pos(WORDS_PER_PIXEL * first as u128);
        Self { rng }
    }

    /// The next pixel's draws: the dropout uniform, then Box-Muller n = √(−2 ln u₁) cos(2π u₂)
    /// with u₁ ∈ (0, 1].
    pub(crate) fn next_pixel(&mut self) -> PixelDraws {
        let dropout = unit(self.rng.next_u64());
        let u1 = 1.0 - unit(self.rng.next_u64());
        let u2 = unit(self.rng.next_u64());
        let normal = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        PixelDraws { dropout, normal }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_bad_values_name_their_key() {
        assert!(DepthNoise::none().validate().is_ok());
        assert!(DepthNoise::d435i().validate().is_ok());
        assert_eq!(DepthNoise::default(), DepthNoise::d435i());
        let cases: [(&str, DepthNoise); 5] = [
            (
                "sigma_at_1m",
                DepthNoise {
                    sigma_at_1m: f64::NAN,
                    ..DepthNoise::d435i()
                },
            ),
            (
                "dropout_edge",
                DepthNoise {
                    dropout_edge: 1.5,
                    ..DepthNoise::d435i()
                },
            ),
            (
                "edge_jump",
                DepthNoise {
                    edge_jump: 0.0,
                    ..DepthNoise::d435i()
                },
            ),
            (
                "edge_width",
                DepthNoise {
                    edge_width: 0,
                    ..DepthNoise::d435i()
                },
            ),
            (
                "max_range",
                DepthNoise {
                    max_range: 70.0,
                    ..DepthNoise::d435i()
                },
            ),
        ];
        for (key, n) in cases {
            assert_eq!(n.validate().unwrap_err().key, key);
        }
        // σ(2 m) = 0.001 · 2² = 0.004 m.
        assert!((DepthNoise::d435i().sigma(2.0) - 0.004).abs() < 1e-15);
    }

    #[test]
    fn params_list_every_key_with_its_default() {
        let d = DepthNoise::d435i();
        let keys: Vec<&str> = PARAMS.iter().map(|p| p.key).collect();
        assert_eq!(
            keys,
            [
                "sigma_at_1m",
                "dropout_edge",
                "edge_jump",
                "edge_width",
                "max_range"
            ]
        );
        let defaults: Vec<f64> = PARAMS.iter().map(|p| p.default.parse().unwrap()).collect();
        assert_eq!(
            defaults,
            [
                d.sigma_at_1m,
                d.dropout_edge,
                d.edge_jump,
                d.edge_width as f64,
                d.max_range
            ]
        );
    }

    #[test]
    fn pixel_draws_are_standard_and_reproducible() {
        let n = 20_000;
        let mut st = PixelStream::at(7, 0);
        let draws: Vec<PixelDraws> = (0..n).map(|_| st.next_pixel()).collect();
        let xs: Vec<f64> = draws.iter().map(|d| d.normal).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Standard errors: mean 1/√n = 0.007, variance √(2/n) = 0.01; allow 4 of them.
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.04, "{var}");
        // Binomial standard error √(0.25 · 0.75 / n) = 0.0031; allow 4.
        let drop = draws.iter().filter(|d| d.dropout < 0.25).count() as f64 / n as f64;
        assert!((drop - 0.25).abs() < 0.013, "{drop}");
        // Starting at pixel 12 345 gives that pixel's draws, whatever came before.
        let d = PixelStream::at(7, 12_345).next_pixel();
        assert_eq!(
            (d.dropout, d.normal),
            (draws[12_345].dropout, draws[12_345].normal)
        );
        assert_ne!(PixelStream::at(8, 12_345).next_pixel().normal, d.normal);
    }
}
