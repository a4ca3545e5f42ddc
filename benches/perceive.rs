//! The whole `perceive` pipeline on one rendered 640×480 snapshot with five objects (issue 3,
//! item 13: target 150 ms on this 2-core machine, threads allowed; the single-thread figure is
//! recorded too).
//!
//! The scene is `guider_render::test_scenes::five_objects()` (a table, two 5 cm cubes, a 12 cm
//! coffee can, a fruit and a drill) rendered once with the D435i-like depth noise. One iteration
//! builds the built-in config's perception stages (`readout.detections` and its upstream) and
//! runs them on the snapshot: depth reprojection, plane removal, normals and HDBSCAN, prompted
//! segmentation, the three feasibility checks, saliency, fusion, the cascade and pooling. Reading
//! the PNG files and writing the stage maps are not part of it (they are I/O, not perception).
//!
//! Before measuring, the bench runs the pipeline [`SPLIT_RUNS`] times with per-stage profiling
//! (`Pipeline::set_profiling`) and prints each stage's median time to stderr.
//!
//! Run with `cargo bench --bench perceive` (and `RAYON_NUM_THREADS=1 cargo bench --bench
//! perceive` for the single-thread figure); see `docs/performance.md` for the numbers.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use guider_core::perception::Snapshot;
use guider_core::{Output, Plan};
use guider_render::{render, DepthNoise};

/// Profiled runs behind the printed per-stage split.
const SPLIT_RUNS: usize = 15;

fn plan() -> Plan {
    let mut plan = guider::commands::load_plan(None).expect("the built-in config loads");
    let det = plan
        .detections
        .expect("the built-in config has a detections readout");
    plan.retain_upstream_of(&[det]);
    plan
}

fn snapshot() -> Arc<Snapshot> {
    let (scene, cam) = guider_render::test_scenes::five_objects().expect("scene");
    let r = render(&scene, &cam, &DepthNoise::d435i(), 7).expect("render");
    Arc::new(Snapshot {
        t_ns: 0,
        rgb: r.rgb,
        depth: r.depth,
        intrinsics: cam.intrinsics,
        pose: cam.pose,
    })
}

fn objects(p: &guider_core::Pipeline) -> usize {
    let det = p.plan().detections.expect("kept");
    match p.handle(det).output() {
        Output::Detections(d) => d.objects.len(),
        _ => 0,
    }
}

fn bench(c: &mut Criterion) {
    let snap = snapshot();
    // Per-stage split, median over the profiled runs.
    let mut per_stage: Vec<(String, Vec<f64>)> = Vec::new();
    for _ in 0..SPLIT_RUNS {
        let p = guider::perceive::run_snapshot(plan(), snap.clone()).expect("perceive runs");
        for (i, t) in p.stage_times().into_iter().enumerate() {
            if per_stage.len() <= i {
                per_stage.push((t.name.clone(), Vec::new()));
            }
            per_stage[i].1.push(t.total.as_secs_f64() * 1e3);
        }
    }
    let threads = rayon::current_num_threads();
    eprintln!("perceive: per-stage median of {SPLIT_RUNS} runs, {threads} rayon thread(s)");
    let mut sum = 0.0;
    for (name, mut ms) in per_stage {
        ms.sort_by(f64::total_cmp);
        let med = ms[ms.len() / 2];
        sum += med;
        eprintln!("  {name:<16} {med:>8.2} ms");
    }
    eprintln!("  {:<16} {sum:>8.2} ms", "sum of medians");

    let mut g = c.benchmark_group("perceive");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.bench_function(format!("five_objects_640x480/{threads}_threads"), |b| {
        b.iter(|| {
            let p = guider::perceive::run_snapshot(plan(), black_box(snap.clone()))
                .expect("perceive runs");
            black_box(objects(&p))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
