//! Render speed: 1000 frames at 512x512 (target: at most 10 s on 2 cores).
//!
//! `cargo bench --bench render` makes a 1000-frame keypoints file from tests/data/zombie.bvh
//! (779 frames, then again from the start), then times, on every core:
//! - the whole command `celcap render KP --skeleton zombie.bvh --yaw 60 --pitch 15
//!   --size 512x512 -o DIR` in-process (load, solve, draw, PNG-encode, write 1000 files);
//! - the same to one animated GIF;
//! - drawing alone and drawing + PNG encoding, to see where the time goes.
//!
//! Options after `--`: `--frames N` (default 1000), `--runs R` (default 3).

use std::time::{Duration, Instant};

use celcap::formats::keypoints::KeypointsFile;
use celcap::render::output::encode_png;
use celcap::render::{CapsuleFigure, RenderJob, Style, View};
use celcap::skeleton::bvh;
use celcap::solve::{solve_observations, OrbitCamera, SolveOptions};
use celcap::synth::{observe, Rng, View as SynthView};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

mod common;
use common::process_cpu_seconds;

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Best and median wall time of `runs` runs, and the CPU time of the best one.
fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, Duration, Option<f64>) {
    let mut v: Vec<(Duration, Option<f64>)> = (0..runs)
        .map(|_| {
            let c = process_cpu_seconds();
            let t = Instant::now();
            std::hint::black_box(f());
            let wall = t.elapsed();
            (wall, c.zip(process_cpu_seconds()).map(|(a, b)| b - a))
        })
        .collect();
    v.sort_by_key(|x| x.0);
    (v[0].0, v[v.len() / 2].0, v[0].1)
}

fn main() {
    let n = arg("--frames", 1000);
    let runs = arg("--runs", 3).max(1);
    let root = env!("CARGO_MANIFEST_DIR");
    let bvh_path = format!("{root}/tests/data/zombie.bvh");
    let src = std::fs::read_to_string(&bvh_path).unwrap();
    let data = bvh::parse(&src, "zombie").unwrap();
    let skel = &data.skeleton;
    let ppu = 500.0 / skel.rest_span();
    let view = SynthView {
        camera: OrbitCamera::new(20.0, 0.0),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(1);
    let obs: Vec<_> = (0..n)
        .map(|i| {
            let w = data.world_positions(i % data.frame_count());
            observe(skel, &w, &view, 0.0, &mut rng)
        })
        .collect();
    let fps = 1.0 / data.frame_time;
    let tmp = tempfile::tempdir().unwrap();
    let kp = tmp.path().join("kp.json");
    std::fs::write(
        &kp,
        KeypointsFile::from_observations(skel, &obs, Some(fps), Some(ppu)).to_json(),
    )
    .unwrap();
    let threads = rayon::current_num_threads();
    println!(
        "render bench: {n} frames at 512x512, {threads} threads, {} skeleton joints, best / median of {runs}",
        skel.len()
    );

    let cli = |out: &str| {
        let out = tmp.path().join(out);
        celcap::cli::run([
            "celcap".as_ref(),
            "render".as_ref(),
            kp.as_os_str(),
            "--skeleton".as_ref(),
            bvh_path.as_ref(),
            "--yaw".as_ref(),
            "60".as_ref(),
            "--pitch".as_ref(),
            "15".as_ref(),
            "--size".as_ref(),
            "512x512".as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ] as [&std::ffi::OsStr; 13])
        .unwrap();
    };
    let report = |what: &str, (best, median, cpu): (Duration, Duration, Option<f64>)| {
        println!(
            "  {what:<40} best {:>7.3} s  median {:>7.3} s  ({:.2} ms/frame)  cpu {}",
            best.as_secs_f64(),
            median.as_secs_f64(),
            best.as_secs_f64() * 1000.0 / n as f64,
            cpu.map_or("?".into(), |c| format!("{c:.2} s"))
        );
    };
    report(
        "celcap render -o DIR (1000 PNG files)",
        time(runs, || cli("frames")),
    );
    report("celcap render -o OUT.gif", time(runs, || cli("out.gif")));

    // Where the time goes: the library calls the command makes.
    let times: Vec<f64> = (0..n).map(|i| i as f64 / fps).collect();
    let solved = solve_observations(
        skel,
        &obs,
        &times,
        &SolveOptions {
            pixels_per_unit: Some(ppu),
            ..Default::default()
        },
    )
    .unwrap();
    report(
        "solve only",
        time(runs, || {
            solve_observations(
                skel,
                &obs,
                &times,
                &SolveOptions {
                    pixels_per_unit: Some(ppu),
                    ..Default::default()
                },
            )
        }),
    );
    let figure = CapsuleFigure::new(skel);
    let poses: Vec<&[Option<DVec3>]> = solved
        .solution
        .poses
        .iter()
        .map(|p| p.joints.as_slice())
        .collect();
    let style = Style::for_size(512, 512);
    let job = RenderJob {
        figure: &figure,
        views: vec![View::fit(
            &figure,
            &poses,
            OrbitCamera::new(60.0, 15.0),
            DVec2::splat(512.0),
            24.0,
        )],
        poses,
        style,
        width: 512,
        height: 512,
        original: None,
    };
    report(
        "draw only",
        time(runs, || {
            (0..n)
                .into_par_iter()
                .map(|k| job.render(k).unwrap().len())
                .sum::<usize>()
        }),
    );
    report(
        "draw + PNG encode",
        time(runs, || {
            (0..n)
                .into_par_iter()
                .map(|k| encode_png(&job.render(k).unwrap()).unwrap().len())
                .sum::<usize>()
        }),
    );
}
