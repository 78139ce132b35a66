//! Speed of the default whole-shot solve: 1000 frames of a 31-joint skeleton (the
//! jumping-jacks motion capture, looped), 1 px click noise, bits on the first frame only, scale
//! estimated; and the same with the scale given. Target: at most 5 ms.

use celcap::skeleton::bvh;
use celcap::solve::{solve_observations, FrameObs, OrbitCamera, SolveOptions};
use celcap::synth::{observe, Rng, View};
use criterion::{criterion_group, Criterion};
use glam::DVec2;

mod common;
use common::process_cpu_seconds;

fn shot() -> (celcap::skeleton::Skeleton, Vec<FrameObs>, Vec<f64>, f64) {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/jumping_jacks.bvh"
    ))
    .unwrap();
    let data = bvh::parse(&src, "jumping_jacks").unwrap();
    let skel = data.skeleton.clone();
    assert_eq!(skel.len(), 31);
    let ppu = 500.0 / skel.rest_span();
    let view = View {
        camera: OrbitCamera::new(45.0, 10.0),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(7);
    let n = data.frame_count();
    let frames: Vec<FrameObs> = (0..1000)
        .map(|f| {
            // Back and forth through the clip, so the loop has no jump.
            let k = f % (2 * n - 2);
            let k = if k < n { k } else { 2 * n - 2 - k };
            let mut o = observe(&skel, &data.world_positions(k), &view, 1.0, &mut rng);
            if f > 0 {
                o.depth = vec![None; skel.len()];
            }
            o
        })
        .collect();
    let times = (0..1000).map(|f| f as f64 / 30.0).collect();
    (skel, frames, times, ppu)
}

fn bench(c: &mut Criterion) {
    let (skel, frames, times, ppu) = shot();
    c.bench_function(
        "solve_observations 1000x31 1px first-bits estimated-scale",
        |b| {
            b.iter(|| solve_observations(&skel, &frames, &times, &SolveOptions::default()).unwrap())
        },
    );
    let given = SolveOptions {
        pixels_per_unit: Some(ppu),
        ..Default::default()
    };
    c.bench_function(
        "solve_observations 1000x31 1px first-bits given-scale",
        |b| b.iter(|| solve_observations(&skel, &frames, &times, &given).unwrap()),
    );
    // What the annotator's `b` (ask for a bit) and `solve --ask` cost: the margins too.
    let doubts = SolveOptions {
        doubts: true,
        ..given.clone()
    };
    c.bench_function(
        "solve_observations 1000x31 1px first-bits given-scale with doubts",
        |b| b.iter(|| solve_observations(&skel, &frames, &times, &doubts).unwrap()),
    );
}

criterion_group!(benches, bench);

/// CPU time per solve (both threads counted): what a loaded machine's wall time hides.
fn cpu_per_solve() {
    let (skel, frames, times, ppu) = shot();
    for (name, options) in [
        ("estimated-scale", SolveOptions::default()),
        (
            "given-scale",
            SolveOptions {
                pixels_per_unit: Some(ppu),
                ..Default::default()
            },
        ),
    ] {
        let reps = 100;
        let (c0, w0) = (process_cpu_seconds(), std::time::Instant::now());
        for _ in 0..reps {
            std::hint::black_box(solve_observations(&skel, &frames, &times, &options).unwrap());
        }
        let cpu = c0
            .zip(process_cpu_seconds())
            .map_or(f64::NAN, |(a, b)| (b - a) / reps as f64 * 1e3);
        let wall = w0.elapsed().as_secs_f64() / reps as f64 * 1e3;
        println!("solve_observations 1000x31 1px first-bits {name}: CPU {cpu:.2} ms per solve, wall {wall:.2} ms");
    }
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    cpu_per_solve();
}
