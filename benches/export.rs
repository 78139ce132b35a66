//! Export speed: 10 000 frames x 31 joints (the jumping-jacks capture looped) from solved joints
//! to BVH text and to GLB bytes, the joint rotations included. Targets: BVH <= 100 ms,
//! GLB <= 200 ms (docs/exports.md has the figures).
//!
//! Two measurements: wall time (criterion's default) and, on Linux, the CPU time of the
//! benchmark thread (from /proc/thread-self/schedstat), which a machine shared with other jobs
//! does not inflate.

use celcap::export::{self, gltf, mesh, Motion};
use celcap::skeleton::bvh;
use celcap::solve::FramePose;
use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn poses() -> (celcap::skeleton::Skeleton, Vec<FramePose>, Vec<f64>) {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/jumping_jacks.bvh"
    ))
    .unwrap();
    let d = bvh::parse(&src, "jj").unwrap();
    let n = d.frame_count();
    let poses: Vec<FramePose> = (0..10_000)
        .map(|f| FramePose {
            joints: d.world_positions(f % n).into_iter().map(Some).collect(),
            clamped: Vec::new(),
        })
        .collect();
    let times = (0..poses.len()).map(|f| f as f64 / 30.0).collect();
    (d.skeleton.clone(), poses, times)
}

/// CPU time of the calling thread, in nanoseconds.
struct ThreadCpu;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (f, unit) = if typical < 1e3 {
            (1.0, "ns cpu")
        } else if typical < 1e6 {
            (1e-3, "us cpu")
        } else if typical < 1e9 {
            (1e-6, "ms cpu")
        } else {
            (1e-9, "s cpu")
        };
        values.iter_mut().for_each(|v| *v *= f);
        unit
    }
    fn scale_throughputs(&self, _: f64, _: &Throughput, _: &mut [f64]) -> &'static str {
        "ns cpu"
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        thread_cpu_ns().saturating_sub(i)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

fn run<M: Measurement>(c: &mut Criterion<M>, label: &str) {
    let (skel, poses, times) = poses();
    assert_eq!(skel.len(), 31);
    let m = mesh::generated(&skel);
    let mut g = c.benchmark_group(format!("export 10000x31 {label}"));
    g.sample_size(20);
    g.bench_function("bvh", |b| {
        b.iter(|| {
            let motion = Motion::from_poses(&skel, &poses, &times);
            export::bvh_text(&skel, &motion, 30.0, &mut |_| {}).unwrap()
        })
    });
    g.bench_function("glb", |b| {
        b.iter(|| {
            let motion = Motion::from_poses(&skel, &poses, &times);
            let (root, bin) = gltf::build(&skel, &motion, &m, gltf::BufferUri::Glb, &mut |_| {});
            gltf::to_glb(&root, bin).unwrap()
        })
    });
    let motion = Motion::from_poses(&skel, &poses, &times);
    g.bench_function("rotations only", |b| {
        b.iter(|| Motion::from_poses(&skel, &poses, &times))
    });
    g.bench_function("bvh text only", |b| {
        b.iter(|| export::bvh::write_bvh(&skel, &motion, 1.0 / 30.0))
    });
    g.finish();
}

fn wall(c: &mut Criterion) {
    run(c, "wall");
}

fn cpu(c: &mut Criterion<ThreadCpu>) {
    run(c, "cpu");
}

criterion_group!(wall_time, wall);
criterion_group! {
    name = cpu_time;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = cpu
}
criterion_main!(wall_time, cpu_time);
