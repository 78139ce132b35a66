//! `celcap bench-accuracy` (hidden): the accuracy benchmark of the default whole-shot solve.
//!
//! Real BVH motions resampled to an animation frame rate, seen by orthographic cameras at several
//! yaw angles with a fixed figure span on screen, clicked with Gaussian noise, with near/far bits
//! on every frame, on key frames, on the first frame only or on none, and the scale given or left
//! to the solver.
//! Prints, per setting, the mean root-relative joint error (mm for a figure scaled to a 1.7 m
//! span), its 95th percentile, the rate of wrong near/far bits and the worst scale error.

use std::path::PathBuf;

use clap::Args;
use glam::{DVec2, DVec3};

use crate::error::{InputError, Result};
use crate::formats::read_text;
use crate::skeleton::bvh::{self, BvhData, Channel};
use crate::skeleton::Skeleton;
use crate::solve::ask::most_doubtful;
use crate::solve::prior::hinges;
use crate::solve::{solve_observations, Depth, FrameObs, OrbitCamera, SolveOptions};
use crate::synth::{observe, stand_upright, to_view, Rng, View};

#[derive(Debug, Args)]
pub struct BenchAccuracyArgs {
    /// BVH files (default: the motions in tests/data).
    pub bvh: Vec<PathBuf>,
    /// Frame rate to resample the motions to.
    #[arg(long, default_value_t = 24.0)]
    pub fps: f64,
    /// View yaws in degrees, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 45.0, 90.0, 135.0], allow_hyphen_values = true)]
    pub yaw: Vec<f64>,
    /// View pitch in degrees (positive looks down).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub pitch: f64,
    /// Click noise levels in pixels (standard deviation), comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 1.0, 2.0])]
    pub noise: Vec<f64>,
    /// Which bits to give: all, first, none, key:N (the bits of every N-th frame, from the first:
    /// key frames; comma separated).
    #[arg(long, value_delimiter = ',', default_values_t = ["all".to_string(), "first".to_string(), "none".to_string()])]
    pub bits: Vec<String>,
    /// Scale: given, estimated (comma separated).
    #[arg(long, value_delimiter = ',', default_values_t = ["given".to_string(), "estimated".to_string()])]
    pub scale: Vec<String>,
    /// The figure's rest span on screen, pixels.
    #[arg(long, default_value_t = 500.0)]
    pub span_px: f64,
    /// Smoothing strength (assumed click noise, px); default: the solver's own choice.
    #[arg(long)]
    pub smoothing: Option<f64>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one line per motion and view too.
    #[arg(short, long)]
    pub verbose: bool,
    /// Per motion and view, the bones whose wrong near/far bits cost the most.
    #[arg(long)]
    pub bones: bool,
    /// After the bits given, this many more answered as an animator would: each time, the true
    /// bit where the solver asks for one (`solve::ask::most_doubtful`), then the shot solved
    /// again.
    #[arg(long, default_value_t = 0)]
    pub ask: usize,
    /// Look at the motions in their own axes (a z-up motion is then turned about a horizontal
    /// axis by the yaws) instead of standing them upright.
    #[arg(long)]
    pub keep_axes: bool,
    /// Leave out the joints whose names contain this (and every joint below them), as in a
    /// file where they are End Sites: `--cut Toe` takes the toes off the feet
    #[arg(long)]
    pub cut: Option<String>,
    /// Leave each click but the root's out with this chance (0 to 1), as a detector's misses
    /// or an animator's skipped joints: the solve gives no position for it, nor for the joints
    /// below it, in that frame, and the errors are over the joints it gives
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Move each click (the root's too) with this chance (0 to 1) by 10 to 40 px in a random
    /// direction, as an animator's slip onto a neighbouring line of the drawing (on top of the
    /// noise)
    #[arg(long, default_value_t = 0.0)]
    pub misclick: f64,
    /// Each drawing held for this many frames, as cartoon animation on twos or threes: the
    /// motion resampled to `fps / hold` and each of its poses shown `hold` times at `fps`, each
    /// frame clicked on its own
    #[arg(long, default_value_t = 1)]
    pub hold: usize,
    /// Put the bones leaving the root (the hips and the spine's first segment) in one plane
    /// across the body's forward, as the human and cartoon plugins' and many capture
    /// skeletons' are (such a pelvis has no handedness); the motion is played on the changed
    /// skeleton
    #[arg(long)]
    pub flat_pelvis: bool,
}

/// A motion resampled to `fps`: channel values interpolated linearly (angles the short way).
pub fn resample(data: &BvhData, fps: f64) -> Vec<Vec<DVec3>> {
    let n = data.frame_count();
    if n == 0 {
        return Vec::new();
    }
    let duration = (n - 1) as f64 * data.frame_time;
    let count = (duration * fps).floor() as usize + 1;
    let mut tmp = data.clone();
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let t = k as f64 / fps / data.frame_time;
        let i = (t.floor() as usize).min(n - 1);
        let i1 = (i + 1).min(n - 1);
        let a = t - i as f64;
        let (r0, r1) = (&data.frames[i], &data.frames[i1]);
        let mut row = r0.clone();
        for chans in &data.channels {
            for &(c, idx) in chans {
                let (v0, v1) = (r0[idx], r1[idx]);
                let dv = match c {
                    Channel::RotX | Channel::RotY | Channel::RotZ => {
                        (v1 - v0 + 540.0).rem_euclid(360.0) - 180.0
                    }
                    _ => v1 - v0,
                };
                row[idx] = v0 + a * dv;
            }
        }
        tmp.frames = vec![row];
        out.push(tmp.world_positions(0));
    }
    out
}

/// The motion without the joints whose names contain `part` and the joints below them
/// (`--cut`, [`crate::skeleton::Skeleton::without`]), the world positions kept for the rest
/// (the channels are left as they were: the motion is already resampled).
fn cut_joints(
    mut data: BvhData,
    worlds: Vec<Vec<DVec3>>,
    part: &str,
) -> std::result::Result<(BvhData, Vec<Vec<DVec3>>), InputError> {
    let skel = &data.skeleton;
    let (cut, old) = skel
        .without(|j| skel.name(j).contains(part))
        .map_err(|e| InputError::new(format!("--cut {part}: {}", e.message)))?;
    let worlds = worlds
        .iter()
        .map(|w| old.iter().map(|&o| w[o]).collect())
        .collect();
    data.skeleton = cut;
    Ok((data, worlds))
}

/// [`BenchAccuracyArgs::flat_pelvis`]: the root's rigid children's rest offsets without their
/// part along the body's forward (from the feet of the rest pose).
fn flatten_pelvis(skel: &mut Skeleton) -> std::result::Result<(), InputError> {
    let forward = hinges(skel).iter().find_map(|h| h.front).ok_or_else(|| {
        InputError::new("--flat-pelvis: no legs with feet found to say which way the body faces")
    })?;
    for c in skel.rigid_children(0) {
        let o = skel.joints[c].offset;
        skel.joints[c].offset = o - o.dot(forward) * forward;
    }
    Ok(())
}

/// Errors of one run.
#[derive(Debug, Default, Clone)]
pub struct RunErrors {
    /// Root-relative joint errors, mm on a 1.7 m figure.
    pub errors_mm: Vec<f64>,
    /// The same in the picture plane only.
    pub xy_mm: Vec<f64>,
    pub wrong_bits: usize,
    pub bits: usize,
    /// Relative scale error (estimated / true - 1).
    pub scale_error: f64,
    /// The smoothing strength the solver used.
    pub smoothing: f64,
    /// Per bone: its name, what its wrong bits add to the mean error (mm, an upper bound: twice
    /// its true depth times the joints it carries) and how many frames it was wrong on.
    pub per_bone: Vec<(String, f64, usize)>,
}

/// Which bits a run gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BitsGiven {
    All,
    First,
    None,
    /// Every `n`-th frame's, from the first (key frames).
    Key(usize),
}

/// One motion, one view, one setting.
#[allow(clippy::too_many_arguments)]
pub fn run_one(
    data: &BvhData,
    worlds: &[Vec<DVec3>],
    fps: f64,
    yaw: f64,
    pitch: f64,
    span_px: f64,
    noise: f64,
    bits: BitsGiven,
    scale_given: bool,
    smoothing: Option<f64>,
    seed: u64,
    ask: usize,
    drop: f64,
    misclick: f64,
) -> RunErrors {
    let skel = &data.skeleton;
    let span = skel.rest_span();
    let ppu = span_px / span;
    let view = View {
        camera: OrbitCamera::new(yaw, pitch),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(seed);
    let mut obs: Vec<FrameObs> = worlds
        .iter()
        .map(|w| observe(skel, w, &view, noise, &mut rng))
        .collect();
    let truth_bits: Vec<Vec<Option<Depth>>> = obs.iter().map(|o| o.depth.clone()).collect();
    if drop > 0.0 {
        // Its own draws: the clicks' noise is the same with and without.
        let mut miss = Rng::new(seed ^ 0x5EED_D809);
        for o in &mut obs {
            for j in 1..skel.len() {
                if miss.uniform() < drop {
                    o.points[j] = None;
                    o.depth[j] = None;
                }
            }
        }
    }
    if misclick > 0.0 {
        // Its own draws too.
        let mut slip = Rng::new(seed ^ 0x5117_C11C);
        for o in &mut obs {
            for p in o.points.iter_mut().flatten() {
                if slip.uniform() < misclick {
                    let (a, r) = (
                        std::f64::consts::TAU * slip.uniform(),
                        10.0 + 30.0 * slip.uniform(),
                    );
                    *p += r * DVec2::new(a.cos(), a.sin());
                }
            }
        }
    }
    for (f, o) in obs.iter_mut().enumerate() {
        let keep = match bits {
            BitsGiven::All => true,
            BitsGiven::First => f == 0,
            BitsGiven::None => false,
            BitsGiven::Key(n) => f % n == 0,
        };
        if !keep {
            o.depth = vec![None; skel.len()];
        }
    }
    let times: Vec<f64> = (0..obs.len()).map(|i| i as f64 / fps).collect();
    let options = SolveOptions {
        pixels_per_unit: scale_given.then_some(ppu),
        smoothing,
        ..Default::default()
    };
    let mut out = RunErrors::default();
    for _ in 0..ask {
        let asking = SolveOptions {
            doubts: true,
            ..options.clone()
        };
        let Some(s) = solve_observations(skel, &obs, &times, &asking) else {
            break;
        };
        if let Some((f, j)) = most_doubtful(skel, &s.solution) {
            obs[f].depth[j] = truth_bits[f][j];
        }
    }
    let Some(solved) = solve_observations(skel, &obs, &times, &options) else {
        return out;
    };
    out.scale_error = solved.scales.pixels_per_unit / ppu - 1.0;
    out.smoothing = solved.smoothing;
    // Per bone: what its wrong bits cost (twice its true depth, over every joint it carries).
    let nj = skel.len();
    let mut cost = vec![0.0; nj];
    let mut wrongs = vec![0usize; nj];
    let carried: Vec<usize> = (0..nj).map(|j| skel.carried_by(j)).collect();
    for (f, (w, pose)) in worlds.iter().zip(&solved.solution.poses).enumerate() {
        let truth: Vec<DVec3> = w.iter().map(|&p| to_view(&view, p)).collect();
        for j in 1..nj {
            let Some(p) = skel.joints[j].parent else {
                continue;
            };
            if truth_bits[f][j] != solved.solution.bits[f].get(j).copied() {
                cost[j] +=
                    2.0 * (truth[j].z - truth[p].z).abs() / span * 1700.0 * carried[j] as f64;
                wrongs[j] += 1;
            }
        }
        let Some(root) = pose.joints[0] else { continue };
        for (j, p) in pose.joints.iter().enumerate().skip(1) {
            let Some(p) = p else { continue };
            let e = ((*p - root) - (truth[j] - truth[0])).length();
            out.errors_mm.push(e / span * 1700.0);
            let exy = ((*p - root) - (truth[j] - truth[0])).truncate().length();
            out.xy_mm.push(exy / span * 1700.0);
            if let (Some(t), Some(b)) = (truth_bits[f][j], solved.solution.bits[f].get(j)) {
                out.bits += 1;
                if t != *b {
                    out.wrong_bits += 1;
                }
            }
        }
    }
    let total = worlds.len().min(solved.solution.poses.len()) * nj.saturating_sub(1);
    out.per_bone = (1..nj)
        .map(|j| {
            (
                skel.joints[j].name.clone(),
                cost[j] / total.max(1) as f64,
                wrongs[j],
            )
        })
        .collect();
    out
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    v[k]
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

pub fn run(a: &BenchAccuracyArgs) -> Result<()> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(InputError::new("--fps must be positive").into());
    }
    if a.hold == 0 {
        return Err(InputError::new("--hold must be a whole number of frames above 0").into());
    }
    if !(0.0..=1.0).contains(&a.drop) {
        return Err(InputError::new("--drop must be a chance from 0 to 1").into());
    }
    if !(0.0..=1.0).contains(&a.misclick) {
        return Err(InputError::new("--misclick must be a chance from 0 to 1").into());
    }
    let files: Vec<PathBuf> = if a.bvh.is_empty() {
        ["dab.bvh", "jumping_jacks.bvh", "zombie.bvh"]
            .iter()
            .map(|f| PathBuf::from("tests/data").join(f))
            .collect()
    } else {
        a.bvh.clone()
    };
    let mut motions = Vec::new();
    for path in &files {
        let src = read_text(path)?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("bvh");
        let mut data = bvh::parse(&src, stem).map_err(|e| e.in_file(path))?;
        if a.flat_pelvis {
            flatten_pelvis(&mut data.skeleton).map_err(|e| e.in_file(path))?;
        }
        // Stood upright: the views turn the figure about its vertical axis.
        let mut worlds: Vec<Vec<DVec3>> = resample(&data, a.fps / a.hold as f64)
            .into_iter()
            .flat_map(|w| std::iter::repeat_n(w, a.hold))
            .collect();
        if !a.keep_axes {
            stand_upright(&data.skeleton, &mut worlds);
        }
        let (data, worlds) = match &a.cut {
            Some(part) => cut_joints(data, worlds, part).map_err(|e| e.in_file(path))?,
            None => (data, worlds),
        };
        motions.push((stem.to_string(), data, worlds));
    }
    let parse_bits = |s: &str| -> Result<BitsGiven> {
        match s {
            "all" => Ok(BitsGiven::All),
            "first" => Ok(BitsGiven::First),
            "none" => Ok(BitsGiven::None),
            o => match o.strip_prefix("key:").map(str::parse::<usize>) {
                Some(Ok(n)) if n > 0 => Ok(BitsGiven::Key(n)),
                _ => Err(InputError::new(format!(
                    "--bits: unknown '{o}' (all, first, none, key:N with N a whole number of frames above 0)"
                ))
                .into()),
            },
        }
    };
    let bits_given: Vec<BitsGiven> = a
        .bits
        .iter()
        .map(|b| parse_bits(b))
        .collect::<Result<_>>()?;
    println!(
        "celcap accuracy: {} motions at {} fps, yaws {:?}, pitch {}, span {} px, smoothing {}{}",
        motions.len(),
        a.fps,
        a.yaw,
        a.pitch,
        a.span_px,
        a.smoothing.map_or("auto".into(), |s| format!("{s}")),
        if a.ask > 0 {
            format!(", {} bits asked for", a.ask)
        } else {
            String::new()
        }
    );
    println!(
        "{:>6} {:>6} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "noise", "bits", "scale", "mean mm", "P95 mm", "wrong bits", "scale err"
    );
    for scale in &a.scale {
        let given = match scale.as_str() {
            "given" => true,
            "estimated" => false,
            o => {
                return Err(
                    InputError::new(format!("--scale: unknown '{o}' (given, estimated)")).into(),
                )
            }
        };
        for &noise in &a.noise {
            for (b, &bits) in a.bits.iter().zip(&bits_given) {
                let mut all = Vec::new();
                let mut xy = Vec::new();
                let (mut wrong, mut total) = (0, 0);
                let mut worst_scale: f64 = 0.0;
                for (name, data, worlds) in &motions {
                    for (vi, &yaw) in a.yaw.iter().enumerate() {
                        let r = run_one(
                            data,
                            worlds,
                            a.fps,
                            yaw,
                            a.pitch,
                            a.span_px,
                            noise,
                            bits,
                            given,
                            a.smoothing,
                            a.seed.wrapping_add(vi as u64 * 7919),
                            a.ask,
                            a.drop,
                            a.misclick,
                        );
                        if a.verbose {
                            let mut e = r.errors_mm.clone();
                            println!(
                                "  {name:>14} yaw {yaw:>5}: noise {noise} bits {b} scale {scale}: mean {:.2} mm, P95 {:.2} mm, wrong bits {:.2} %, scale {:+.3} %, smoothing {:.3} px",
                                mean(&e),
                                percentile(&mut e, 0.95),
                                100.0 * r.wrong_bits as f64 / r.bits.max(1) as f64,
                                100.0 * r.scale_error,
                                r.smoothing
                            );
                        }
                        if a.bones {
                            let mut worst = r.per_bone.clone();
                            worst.sort_by(|x, y| y.1.total_cmp(&x.1));
                            let list: Vec<String> = worst
                                .iter()
                                .take(6)
                                .filter(|w| w.2 > 0)
                                .map(|(n, mm, f)| format!("{n} {mm:.1} mm ({f} frames)"))
                                .collect();
                            println!(
                                "  {name:>14} yaw {yaw:>5}: wrong bits cost: {}",
                                list.join(", ")
                            );
                        }
                        all.extend(r.errors_mm);
                        xy.extend(r.xy_mm);
                        wrong += r.wrong_bits;
                        total += r.bits;
                        if r.scale_error.abs() > worst_scale.abs() {
                            worst_scale = r.scale_error;
                        }
                    }
                }
                let m = mean(&all);
                let p95 = percentile(&mut all, 0.95);
                println!(
                    "{:>6} {:>6} {:>10} {:>10.3} {:>10.3} {:>9.2}% {:>11.3}%",
                    noise,
                    b,
                    scale,
                    m,
                    p95,
                    100.0 * wrong as f64 / total.max(1) as f64,
                    100.0 * worst_scale
                );
                if a.verbose {
                    println!("       in-plane part: mean {:.3} mm", mean(&xy));
                }
            }
        }
    }
    Ok(())
}
