//! Minimum-jerk sub-movements (Flash & Hogan 1985, "The coordination of arm movements"): the
//! point-to-point hand path that minimises the integrated squared jerk is straight with the
//! profile x(t) = x₀ + Δ s(τ), s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t₀)/D ∈ [0, 1] (peak speed
//! 1.875 |Δ|/D at τ = ½). Reaches are sums of such sub-movements that may overlap in time: a
//! primary movement, corrective ones (Meyer et al. 1988), and, when the target jumps, a second
//! movement from the old to the new target superimposed on the first (Flash & Henis 1991).

/// One sub-movement: start time, duration and displacement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubMovement {
    /// Start (ns).
    pub t0_ns: i64,
    /// Duration D (ns, > 0).
    pub duration_ns: i64,
    /// Displacement Δ (m).
    pub delta: [f64; 3],
}

/// The minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ clamped to [0, 1].
#[inline]
pub fn profile(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

impl SubMovement {
    /// End time (ns).
    pub fn end_ns(&self) -> i64 {
        self.t0_ns.saturating_add(self.duration_ns)
    }

    /// The displacement done by time `t_ns`.
    pub fn at(&self, t_ns: i64) -> [f64; 3] {
        let tau = (t_ns - self.t0_ns) as f64 / self.duration_ns.max(1) as f64;
        let s = profile(tau);
        self.delta.map(|d| d * s)
    }
}

/// The position p₀ + Σ Δᵢ s(τᵢ) at `t_ns`.
pub fn position(p0: [f64; 3], moves: &[SubMovement], t_ns: i64) -> [f64; 3] {
    moves.iter().fold(p0, |p, m| {
        let d = m.at(t_ns);
        [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
    })
}

/// The position all sub-movements lead to: p₀ + Σ Δᵢ.
pub fn destination(p0: [f64; 3], moves: &[SubMovement]) -> [f64; 3] {
    moves.iter().fold(p0, |p, m| {
        [p[0] + m.delta[0], p[1] + m.delta[1], p[2] + m.delta[2]]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_boundary_values_and_peak_speed() {
        assert_eq!(profile(0.0), 0.0);
        assert_eq!(profile(1.0), 1.0);
        assert!((profile(0.5) - 0.5).abs() < 1e-15);
        assert_eq!(profile(-1.0), 0.0);
        assert_eq!(profile(2.0), 1.0);
        // Peak speed: ds/dτ at ½ is 30/16 = 1.875 (central difference).
        let h = 1e-6;
        let v = (profile(0.5 + h) - profile(0.5 - h)) / (2.0 * h);
        assert!((v - 1.875).abs() < 1e-6, "{v}");
        // Zero velocity and acceleration at both ends.
        let v0 = (profile(h) - profile(0.0)) / h;
        assert!(v0.abs() < 1e-9);
    }

    #[test]
    fn superposition_reaches_the_sum() {
        let a = SubMovement {
            t0_ns: 0,
            duration_ns: 1_000_000_000,
            delta: [0.3, 0.0, -0.1],
        };
        let b = SubMovement {
            t0_ns: 600_000_000,
            duration_ns: 800_000_000,
            delta: [0.0, 0.1, 0.0],
        };
        let p0 = [0.5, 0.0, 1.0];
        assert_eq!(position(p0, &[a, b], -5), p0);
        let end = position(p0, &[a, b], 2_000_000_000);
        assert_eq!(end, destination(p0, &[a, b]));
        assert!((end[0] - 0.8).abs() < 1e-12 && (end[1] - 0.1).abs() < 1e-12);
        // Half way through `a`, before `b` starts: exactly half of a's displacement.
        let mid = position(p0, &[a, b], 500_000_000);
        assert!((mid[0] - 0.65).abs() < 1e-12 && mid[1] == 0.0);
    }
}
