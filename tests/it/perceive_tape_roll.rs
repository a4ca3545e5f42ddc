//! A tape roll's prompt (issue 13): the centroid of a ring lies in its hole, off the cluster, and
//! the member nearest the centroid is the ring's innermost edge point, often a flying pixel
//! between the wall's top and the table seen through the hole. Its depth-continuous region was
//! that one pixel, the mask was dropped and the roll was never an object (8 of the 12 objects
//! missed on `perception-bench --scenes 30 --seed 7`). With `member = "surface"` the prompt is
//! the nearest member on the surface that holds most of the cluster's members: the ring itself.

use guider_core::perception::Detections;
use guider_core::Output;
use guider_render::random_scene::{generate, scene_seed, SceneGenConfig};
use guider_render::render;

/// Renders scene `index` of benchmark seed `bench` as the benchmark does, runs the built-in
/// perception chain up to the pooling, and returns the mask IoU of the best detection on the
/// scene's object called `name`.
fn best_iou(bench: u64, index: u64, name: &str) -> f64 {
    let g = generate(scene_seed(bench, index), &SceneGenConfig::default()).unwrap();
    let r = render(&g.scene, &g.camera, &g.noise, g.noise_seed).unwrap();
    let label = g.objects.iter().find(|o| o.name == name).unwrap().label;
    let truth: Vec<bool> = r.labels.iter().map(|&l| l == label).collect();
    let p = crate::perceive_frame(&r, &g.camera, None);
    let h = p.handle(p.plan().stage_index("pool").unwrap());
    let Output::Detections(d) = h.output() else {
        panic!("pool gives no object list")
    };
    let d: &Detections = d;
    d.objects
        .iter()
        .map(|o| {
            let inter = o
                .mask
                .data
                .iter()
                .zip(&truth)
                .filter(|(a, b)| **a && **b)
                .count();
            let union = o
                .mask
                .data
                .iter()
                .zip(&truth)
                .filter(|(a, b)| **a || **b)
                .count();
            inter as f64 / union.max(1) as f64
        })
        .fold(0.0, f64::max)
}

/// Scenes 0 and 16 of benchmark seed 7: each tape roll was missed (best IoU 0) before.
#[test]
fn perceive_a_tape_roll_whose_centroid_is_in_its_hole() {
    for (index, name) in [(0, "tape_roll_6"), (16, "tape_roll_6")] {
        let iou = best_iou(7, index, name);
        assert!(iou >= 0.8, "scene {index}, {name}: best IoU {iou:.3}");
    }
}
