//! The Ornstein-Uhlenbeck process, the correlated noise of the simulated operator's steering and
//! speed (Uhlenbeck & Ornstein 1930): dn = −n/τ dt + σ √(2/τ) dW, stationary with standard
//! deviation σ and autocorrelation exp(−|Δt|/τ). Human steering corrections are correlated over
//! about a second, not white.
//!
//! It is advanced with its exact discretisation n_{k+1} = a n_k + σ √(1 − a²) ξ_k, a = exp(−Δt/τ),
//! ξ_k standard normal, so the statistics do not depend on the step.

use crate::seed::Draw;

/// One scalar OU process.
#[derive(Debug, Clone)]
pub struct OuProcess {
    a: f64,
    b: f64,
    value: f64,
}

impl OuProcess {
    /// A process of stationary standard deviation `sigma` and correlation time `tau` (s),
    /// stepped every `dt` (s), started from a stationary draw.
    pub fn new(sigma: f64, tau: f64, dt: f64, draw: &mut Draw) -> Self {
        let a = if tau > 0.0 { (-dt / tau).exp() } else { 0.0 };
        Self {
            a,
            b: sigma * (1.0 - a * a).max(0.0).sqrt(),
            value: sigma * draw.normal(),
        }
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Advances one step and returns the new value.
    pub fn step(&mut self, draw: &mut Draw) -> f64 {
        self.value = self.a * self.value + self.b * draw.normal();
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stationary_deviation_and_correlation_time() {
        let (sigma, tau, dt) = (0.2, 0.5, 0.05);
        let mut d = Draw::new(11);
        let mut p = OuProcess::new(sigma, tau, dt, &mut d);
        let xs: Vec<f64> = (0..200_000).map(|_| p.step(&mut d)).collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        // 200 000 steps cover 20 000 τ: the variance is within a few per cent.
        assert!((var.sqrt() - sigma).abs() < 0.01, "{}", var.sqrt());
        // Lag-10 autocorrelation: exp(−10 · 0.05 / 0.5) = e^{-1} = 0.368.
        let lag = 10;
        let cov = xs
            .windows(lag + 1)
            .map(|w| (w[0] - mean) * (w[lag] - mean))
            .sum::<f64>()
            / (n - lag as f64);
        let rho = cov / var;
        assert!((rho - (-1.0f64).exp()).abs() < 0.03, "{rho}");
        // σ = 0 is no noise at all.
        let mut z = OuProcess::new(0.0, tau, dt, &mut d);
        assert!((0..100).all(|_| z.step(&mut d) == 0.0));
    }
}
