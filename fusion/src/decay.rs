//! How a paper decay constant is read (see `docs/paper-notes.md`, "decaying at 0.55").

use serde::Deserialize;

/// Reading of a decay constant γ applied once per layer update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DecayReading {
    /// `B ← γ·B`: γ is the fraction kept (the default reading).
    #[default]
    Retain,
    /// `B ← (1 − γ)·B`: γ is the fraction lost.
    Lose,
}

impl DecayReading {
    /// The per-update retention factor for constant γ.
    pub fn retention(self, gamma: f64) -> f64 {
        match self {
            DecayReading::Retain => gamma,
            DecayReading::Lose => 1.0 - gamma,
        }
    }
}
