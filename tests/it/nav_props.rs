//! Properties of the navigation layers on random drives: beliefs finite and in [0, 1]; a layer
//! with no new evidence never grows.

use guider_core::{GridBelief, MapContext, SparseField};
use guider_cues::motion_evidence::{MotionEvidence, MotionEvidenceConfig};
use guider_fusion::base_layer::{BaseLayer, BaseLayerConfig};
use guider_fusion::motion_layer::{MotionLayer, MotionLayerConfig};
use guider_fusion::synergy_layer::{SynergyLayer, SynergyLayerConfig};
use proptest::prelude::*;

fn map() -> MapContext {
    MapContext::new(guider::demo::warehouse(), 2.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]
    #[test]
    fn beliefs_stay_in_unit_interval_and_idle_layers_never_grow(
        drive in proptest::collection::vec((-11.0f64..11.0, -11.0f64..11.0, -1.0f64..1.0, -1.0f64..1.0), 1..12),
        lambda in 0.0f64..1.0,
        gamma in 0.05f64..1.0,
    ) {
        let m = map();
        let g = *m.geometry();
        let eligible: Vec<bool> = (0..g.len()).map(|c| !m.occupied(c)).collect();
        let mut base = BaseLayer::new(&BaseLayerConfig::default(), &m);
        let mut motion = MotionLayer::new(&MotionLayerConfig { lambda, gamma_decay: gamma, ..Default::default() }, g, eligible);
        let mut syn = SynergyLayer::new(&SynergyLayerConfig::default(), &m);
        let mut ev = MotionEvidence::new(MotionEvidenceConfig::default(), g);
        let mut touched = Vec::new();
        for (x, y, vx, vy) in drive {
            let f = ev.evaluate(x, y, vx, vy).clone();
            base.update();
            motion.update(&f);
            syn.update(&base, &motion);
            touched.extend(f.cells.iter().copied());
        }
        touched.sort_unstable();
        touched.dedup();
        for &c in &touched {
            for v in [base.value(c as usize), motion.value(c as usize), syn.value(c as usize)] {
                prop_assert!(v.is_finite() && (0.0..=1.0).contains(&v));
            }
        }
        // No new evidence: one more update never raises any value.
        let before: Vec<[f32; 3]> = touched.iter().map(|&c| [base.value(c as usize), motion.value(c as usize), syn.value(c as usize)]).collect();
        let no_motion = MotionLayer::new(&MotionLayerConfig::default(), g, vec![true; g.len()]);
        base.update();
        motion.update(&SparseField::default());
        syn.update(&base, &no_motion);
        for (i, &c) in touched.iter().enumerate() {
            let now = [base.value(c as usize), motion.value(c as usize), syn.value(c as usize)];
            for k in 0..3 {
                prop_assert!(now[k] <= before[i][k], "layer {} grew at cell {}: {} -> {}", k, c, before[i][k], now[k]);
            }
        }
    }
}
