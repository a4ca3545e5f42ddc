//! Integration tests of guider-sim, one module per topic. The 25 trials of the study
//! (participants 1-5 × T1-T5) are simulated once at 80 × 60 images and shared
//! ([`common::study`]); the first test to ask builds them (a few seconds in debug).

mod common;
mod configs;
mod determinism;
mod ground_truth;
mod manipulation;
mod navigation;
mod reactions;
mod sensing;
mod styles;
