//! No NaN or infinity reaches any output, for any input the program accepts: hostile shots
//! (coordinates from 1e-12 to 1e12 and beyond, coincident joints, bones drawn far longer than
//! they are, missing joints, zero and extreme segment scales and pixels-per-unit overrides, every
//! root strategy, one frame or many, odd times) on the bundled skeletons and random ones are
//! solved and exported in-process to every format (positions JSON, BVH text, glTF and GLB, a
//! small render), and every number in every output is parsed back and checked finite. A shot the
//! solver refuses is a `None`, never a panic.

#![allow(clippy::needless_range_loop)]

use std::ops::Range;

use celcap::export::{self, bvh as bvh_out, gltf as gltf_out, mesh, Motion};
use celcap::formats::positions;
use celcap::render::{render_pose, CapsuleFigure, Framing, Style, View};
use celcap::skeleton::{load_skeleton, Segment, Skeleton};
use celcap::solve::{
    solve_observations, Depth, FrameObs, OrbitCamera, RootDepth, RootPlan, SolveOptions,
};
use celcap::synth::Rng;
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use serde_json::Value;

/// `10^e` for a uniform exponent in `range`.
fn pow10(rng: &mut Rng, range: Range<f64>) -> f64 {
    10f64.powf(range.start + rng.uniform() * (range.end - range.start))
}

fn pick<T: Copy>(rng: &mut Rng, v: &[T]) -> T {
    v[(rng.next_u64() % v.len() as u64) as usize]
}

/// A random skeleton: a random tree with offsets of one magnitude (10^-12 to 10^12, some bones
/// longer or shorter by up to 10^3), zero-length bones, random segments and contacts.
fn random_skeleton(rng: &mut Rng, joints: usize) -> Skeleton {
    let base = pow10(rng, -12.0..12.0);
    let mut tree = vec![("j0".to_string(), None, DVec3::ZERO)];
    for i in 1..joints {
        let parent = (rng.next_u64() % i as u64) as usize;
        let offset = if rng.uniform() < 0.15 {
            DVec3::ZERO
        } else {
            let m = if rng.uniform() < 0.2 {
                base * pow10(rng, -3.0..3.0)
            } else {
                base
            };
            DVec3::new(rng.gauss(), rng.gauss(), rng.gauss()) * m
        };
        tree.push((format!("j{i}"), Some(format!("j{parent}")), offset));
    }
    let mut s = Skeleton::from_tree("random", &tree).unwrap();
    let segments = (rng.next_u64() % 3) as usize;
    for k in 0..segments {
        s.segments.push(Segment {
            name: format!("seg{k}"),
            bones: Vec::new(),
        });
    }
    if segments > 0 {
        for j in 1..s.len() {
            if rng.uniform() < 0.5 {
                let k = (rng.next_u64() % segments as u64) as usize;
                s.joints[j].segment = Some(k);
                s.segments[k].bones.push(j);
            }
        }
    }
    for j in 1..s.len() {
        if rng.uniform() < 0.2 {
            s.contacts.push(j);
        }
    }
    s.validate().unwrap();
    s
}

/// How the clicks of a shot are made.
#[derive(Debug, Clone)]
struct ClickStyle {
    /// Pixels per unit the figure is drawn at (10^e).
    draw_exp: f64,
    /// Where the figure sits (10^e pixels from the origin).
    offset_exp: f64,
    /// Click noise, relative to the drawn size.
    noise: f64,
    missing: f64,
    coincident: f64,
    /// Clicks thrown anywhere (bones drawn far too long).
    wild: f64,
    /// Clicks at an extreme magnitude (10^12 .. 10^300).
    extreme: f64,
    bits: f64,
}

fn click_style() -> impl Strategy<Value = ClickStyle> {
    (
        -14.0f64..14.0,
        -12.0f64..12.0,
        prop_oneof![Just(0.0), 0.0f64..0.5, Just(10.0)],
        prop_oneof![Just(0.0), Just(0.2), Just(0.7), Just(1.0)],
        prop_oneof![Just(0.0), Just(0.3), Just(1.0)],
        prop_oneof![Just(0.0), Just(0.1), Just(0.6)],
        prop_oneof![Just(0.0), Just(0.05), Just(0.5)],
        prop_oneof![Just(0.0), Just(0.5), Just(1.0)],
    )
        .prop_map(
            |(draw_exp, offset_exp, noise, missing, coincident, wild, extreme, bits)| ClickStyle {
                draw_exp,
                offset_exp,
                noise,
                missing,
                coincident,
                wild,
                extreme,
                bits,
            },
        )
}

/// The clicks of every frame: the rest pose turned a little each frame, drawn orthographically at
/// the style's scale, then spoilt as the style says.
fn clicks(rng: &mut Rng, s: &Skeleton, frames: usize, st: &ClickStyle) -> Vec<FrameObs> {
    let rest = s.rest_positions();
    let ppu = 10f64.powf(st.draw_exp);
    let centre = DVec2::new(rng.gauss(), rng.gauss()) * 10f64.powf(st.offset_exp);
    let size = (s.rest_span() * ppu).max(1e-300);
    (0..frames)
        .map(|f| {
            let q = glam::DQuat::from_euler(
                glam::EulerRot::YXZ,
                0.1 * f as f64 + rng.gauss(),
                0.3 * rng.gauss(),
                0.2 * rng.gauss(),
            );
            let mut o = FrameObs::empty(s.len());
            for j in 0..s.len() {
                let p = q * rest[j];
                let mut uv = centre + DVec2::new(p.x, -p.y) * ppu;
                uv += DVec2::new(rng.gauss(), rng.gauss()) * st.noise * size;
                if let Some(par) = s.parent(j) {
                    if rng.uniform() < st.coincident {
                        if let Some(pp) = o.points[par] {
                            uv = pp;
                        }
                    }
                }
                if rng.uniform() < st.wild {
                    uv = DVec2::new(rng.gauss(), rng.gauss()) * pow10(rng, -12.0..12.0);
                }
                if rng.uniform() < st.extreme {
                    let m = pick(rng, &[1e12, 1e100, 1e200, 1e300, 1.7e308, 1e-300]);
                    uv = DVec2::new(pick(rng, &[-1.0, 1.0]) * m, rng.gauss() * m);
                }
                o.points[j] = (rng.uniform() >= st.missing && uv.is_finite()).then_some(uv);
                if rng.uniform() < st.bits {
                    o.depth[j] = Some(if rng.uniform() < 0.5 {
                        Depth::Near
                    } else {
                        Depth::Far
                    });
                }
            }
            o
        })
        .collect()
}

/// Frame times as the inputs give them: `index / fps` for any positive fps (even ones making
/// infinite times), anything finite in any order, or steps of 1/24.
fn times(rng: &mut Rng, frames: usize, kind: u8) -> (Vec<f64>, Vec<usize>) {
    let mut index = Vec::with_capacity(frames);
    let mut k = 0usize;
    for _ in 0..frames {
        index.push(k);
        k += 1 + if rng.uniform() < 0.2 {
            (rng.next_u64() % 1000) as usize
        } else {
            0
        };
    }
    let t = match kind {
        0 => {
            let fps = pick(rng, &[1e-310, 1e-300, 1e-6, 24.0, 1e6, 1e300]);
            index.iter().map(|&i| i as f64 / fps).collect()
        }
        1 => (0..frames)
            .map(|_| rng.gauss() * pow10(rng, -12.0..12.0))
            .collect(),
        _ => index.iter().map(|&i| i as f64 / 24.0).collect(),
    };
    (t, index)
}

fn hostile_value(rng: &mut Rng) -> f64 {
    pick(rng, &[0.0, 1e-300, 1e-12, 0.5, 1.0, 2.0, 1e12, 1e300, -1.0])
}

fn root_depth(rng: &mut Rng, s: &Skeleton, kind: u8) -> RootDepth {
    match kind % 4 {
        0 => RootDepth::Manual {
            z: pick(rng, &[0.0, 1.0, -1e12, 1e12, 1e300]) * rng.gauss().signum(),
        },
        1 => RootDepth::Contact {
            joint: (rng.next_u64() % s.len() as u64) as usize,
        },
        2 => RootDepth::Velocity,
        _ => RootDepth::Scale {
            distance: pick(rng, &[0.0, -3.0, 1e-12, 10.0, 1e12, 1e300]),
        },
    }
}

/// Every number of a JSON document, checking there is no null where a number belongs.
fn json_numbers(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().expect("a JSON number is an f64")),
        Value::Array(a) => a.iter().for_each(|x| json_numbers(x, out)),
        Value::Object(o) => o.values().for_each(|x| json_numbers(x, out)),
        _ => {}
    }
}

fn check_positions(s: &Skeleton, text: &str) -> Result<(), TestCaseError> {
    let v: Value = serde_json::from_str(text)
        .map_err(|e| TestCaseError::fail(format!("positions JSON does not parse: {e}")))?;
    let mut nums = Vec::new();
    json_numbers(&v, &mut nums);
    prop_assert!(nums.iter().all(|x| x.is_finite()));
    for f in v["frames"].as_array().unwrap() {
        let joints = f["joints"].as_object().unwrap();
        prop_assert_eq!(joints.len(), s.len());
        for (name, p) in joints {
            prop_assert!(
                p.is_null() || p.as_array().is_some_and(|a| a.len() == 3),
                "{}: {}",
                name,
                p
            );
        }
    }
    positions::parse(text, s).map_err(|e| TestCaseError::fail(e.to_string()))?;
    Ok(())
}

/// Every number in a BVH text (the hierarchy's offsets, the frame time, every channel value).
fn check_bvh(s: &Skeleton, text: &str, frames: Option<usize>) -> Result<(), TestCaseError> {
    let (head, motion) = text
        .split_once("MOTION\n")
        .ok_or_else(|| TestCaseError::fail("no MOTION section"))?;
    for line in head.lines() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("OFFSET ") {
            for w in rest.split_whitespace() {
                let x: f64 = w
                    .parse()
                    .map_err(|_| TestCaseError::fail(format!("OFFSET value {w:?}")))?;
                prop_assert!(x.is_finite(), "{}", line);
            }
        }
    }
    let mut lines = motion.lines();
    let count: usize = lines
        .next()
        .and_then(|l| l.strip_prefix("Frames: "))
        .and_then(|n| n.parse().ok())
        .ok_or_else(|| TestCaseError::fail("no Frames: line"))?;
    let frames = frames.unwrap_or(count);
    prop_assert_eq!(count, frames);
    let ft: f64 = lines
        .next()
        .and_then(|l| l.strip_prefix("Frame Time: "))
        .and_then(|n| n.parse().ok())
        .ok_or_else(|| TestCaseError::fail("no Frame Time: line"))?;
    prop_assert!(ft.is_finite() && ft > 0.0, "frame time {}", ft);
    let per_row = 6 + 3 * (s.len() - 1);
    let mut rows = 0;
    let mut small = true;
    for line in lines {
        let vals: Vec<&str> = line.split_whitespace().collect();
        prop_assert_eq!(vals.len(), per_row);
        for w in vals {
            let x: f64 = w
                .parse()
                .map_err(|_| TestCaseError::fail(format!("channel value {w:?}")))?;
            prop_assert!(x.is_finite(), "{}", w);
            small &= x.abs() < 1e30;
        }
        rows += 1;
    }
    prop_assert_eq!(rows, frames);
    // Within what a BVH reader's f32 holds, the file reads back.
    if small && frames > 0 && s.joints.iter().all(|j| j.offset.abs().max_element() < 1e30) {
        let back = celcap::skeleton::bvh::parse(text, "export.bvh")
            .map_err(|e| TestCaseError::fail(format!("the BVH does not read back: {e}")))?;
        prop_assert_eq!(back.frame_count(), frames);
    }
    Ok(())
}

/// The glTF JSON and every float of every accessor in the binary buffer (`bin`: the GLB's own
/// chunk, or the .bin beside a .gltf).
fn check_gltf(g: gltf::Gltf, bin: &[u8], text: &str) -> Result<(), TestCaseError> {
    for a in g.document.accessors() {
        if a.data_type() != gltf::accessor::DataType::F32 {
            continue;
        }
        let view = a.view().unwrap();
        let start = view.offset() + a.offset();
        let len = a.count() * a.size();
        prop_assert!(
            start + len <= bin.len(),
            "accessor {} past the buffer",
            a.index()
        );
        for c in bin[start..start + len].chunks_exact(4) {
            let x = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            prop_assert!(x.is_finite(), "accessor {} holds {}", a.index(), x);
        }
    }
    for doc in [
        serde_json::to_value(g.document.into_json()).unwrap(),
        serde_json::from_str::<Value>(text)
            .map_err(|e| TestCaseError::fail(format!("the glTF JSON does not parse: {e}")))?,
    ] {
        let mut nums = Vec::new();
        json_numbers(&doc, &mut nums);
        prop_assert!(nums.iter().all(|x| x.is_finite()));
        // gltf-json writes a non-finite f32 as null.
        prop_assert!(!doc.to_string().contains("null"), "a null in the glTF JSON");
    }
    Ok(())
}

fn check_glb(glb: &[u8]) -> Result<(), TestCaseError> {
    let g = gltf::Gltf::from_slice(glb)
        .map_err(|e| TestCaseError::fail(format!("the GLB does not read back: {e}")))?;
    let bin = g.blob.clone().unwrap_or_default();
    // The GLB's JSON chunk: 12 bytes of header, then its length and type.
    let n = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let text = std::str::from_utf8(&glb[20..20 + n]).unwrap().to_string();
    check_gltf(g, &bin, &text)
}

/// Solves a shot and writes it to every format, checking every number.
fn solve_and_export(
    s: &Skeleton,
    frames: &[FrameObs],
    times: &[f64],
    index: &[usize],
    options: &SolveOptions,
    bvh_fps: f64,
) -> Result<(), TestCaseError> {
    let Some(solved) = solve_observations(s, frames, times, options) else {
        // Refused cleanly: no scale to be had.
        return Ok(());
    };
    let ppu = solved.scales.pixels_per_unit;
    prop_assert!(ppu.is_finite() && ppu > 0.0, "scale {}", ppu);
    prop_assert!(solved.smoothing.is_finite());
    let poses = &solved.solution.poses;
    prop_assert_eq!(poses.len(), frames.len());
    // How sure each proposed bit is: never NaN nor negative; one row per frame when asked for.
    let doubt = &solved.solution.doubt;
    prop_assert_eq!(doubt.len(), if options.doubts { frames.len() } else { 0 });
    for row in doubt {
        prop_assert!(row.iter().all(|d| *d >= 0.0), "{:?}", row);
    }
    for (f, p) in poses.iter().enumerate() {
        for (j, q) in p.joints.iter().enumerate() {
            if let Some(q) = q {
                prop_assert!(q.is_finite(), "frame {} joint {}: {}", f, j, q);
            }
        }
        for c in &p.clamped {
            prop_assert!(
                c.excess_px.is_finite() && c.excess_frac.is_finite(),
                "{:?} {:?} {:?}",
                c,
                solved.scales,
                solved.estimate
            );
        }
    }

    let out = positions::frames_from_poses(
        poses,
        index,
        &times.iter().map(|&t| Some(t)).collect::<Vec<_>>(),
    );
    check_positions(s, &positions::to_json(s, &out))?;

    let motion = Motion::from_poses(s, poses, times);
    prop_assert!(motion.root.iter().all(|r| r.is_finite()));
    prop_assert!(motion.local.iter().all(|q| q.is_finite()));
    if motion.frames() == 0 {
        return Ok(());
    }
    // BVH, as `celcap export` writes it; a shot whose times span too many frames for a test is
    // written without its in-betweens.
    let span = (motion.times[motion.frames() - 1] - motion.times[0]) * bvh_fps;
    let (text, count) = if span < 3000.0 {
        let text = export::bvh_text(s, &motion, bvh_fps, &mut |_| {}).unwrap();
        let count = (span + 1e-6).floor() as usize + 1;
        (text, count)
    } else {
        (
            bvh_out::write_bvh(s, &motion, 1.0 / bvh_fps),
            motion.frames(),
        )
    };
    check_bvh(s, &text, Some(count))?;

    let m = mesh::generated(s);
    for p in &m.positions {
        prop_assert!(p.iter().all(|x| x.is_finite()), "mesh vertex {:?}", p);
    }
    match gltf_out::try_build(s, &motion, &m, gltf_out::BufferUri::Glb, &mut |_| {}) {
        Ok((root, bin)) => {
            let text = gltf_out::to_gltf_text(&root).unwrap();
            let g = gltf::Gltf::from_slice(text.as_bytes())
                .map_err(|e| TestCaseError::fail(format!("the glTF does not read back: {e}")))?;
            check_gltf(g, &bin, &text)?;
            check_glb(&gltf_out::to_glb(&root, bin).unwrap())?;
        }
        Err(e) => {
            // Refused cleanly: values a glTF's 32-bit floats cannot hold.
            prop_assert!(e.contains("32-bit"), "{}", e);
        }
    }

    // A small render of the first and last frames.
    let figure = CapsuleFigure::new(s);
    let joints: Vec<&[Option<DVec3>]> = poses.iter().map(|p| p.joints.as_slice()).collect();
    let (views, _) = View::fit_shot(
        &figure,
        &joints,
        OrbitCamera::new(30.0, 10.0),
        DVec2::new(48.0, 48.0),
        2.0,
        Framing::Auto,
    );
    // (A view's centre may overflow when the user puts the root 1e300 units away: nothing is
    // drawn then, and the picture is still made.)
    for v in &views {
        let ppu = v.viewport.pixels_per_unit;
        prop_assert!(ppu.is_finite() && ppu > 0.0, "{:?}", v);
    }
    let style = Style::for_size(48, 48);
    for f in [0, poses.len() - 1] {
        prop_assert!(render_pose(&figure, joints[f], &views[f], &style, 48, 48).is_some());
    }
    Ok(())
}

/// The skeletons: every bundled plugin, and random trees.
fn skeleton_for(rng: &mut Rng, which: u8, joints: usize) -> Skeleton {
    match which {
        0 => load_skeleton("human").unwrap(),
        1 => load_skeleton("cartoon").unwrap(),
        2 => load_skeleton("pikachu").unwrap(),
        3 => load_skeleton(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/skeleton_plugins/six_arms.yaml"
        ))
        .unwrap(),
        _ => random_skeleton(rng, joints),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn hostile_shots_give_finite_outputs_or_a_clean_refusal(
        seed in any::<u64>(),
        which in 0u8..8,
        joints in 1usize..24,
        frames in prop_oneof![Just(1usize), 2usize..6, 20usize..60],
        style in click_style(),
        time_kind in 0u8..3,
        ppu in prop_oneof![
            Just(None),
            (-12.0f64..12.0).prop_map(|e| Some(10f64.powf(e))),
            prop::sample::select(vec![1e-300, 1e-30, 1e30, 1e300]).prop_map(Some),
        ],
        smoothing in prop_oneof![Just(None), Just(Some(0.0)), (-6.0f64..6.0).prop_map(|e| Some(10f64.powf(e)))],
        root_kind in 0u8..4,
        ranges in prop::collection::vec((0usize..70, 0usize..70, 0u8..4), 0..3),
        bvh_fps in prop::sample::select(vec![24.0, 1000.0, 0.5, 1e-3]),
    ) {
        let mut rng = Rng::new(seed);
        let s = skeleton_for(&mut rng, which, joints);
        let obs = clicks(&mut rng, &s, frames, &style);
        let (t, index) = times(&mut rng, frames, time_kind);
        let segment_scales = (0..s.segments.len())
            .map(|_| (rng.uniform() < 0.5).then(|| hostile_value(&mut rng)))
            .collect();
        let mut root = RootPlan::uniform(root_depth(&mut rng, &s, root_kind));
        for (a, b, k) in ranges {
            root.ranges.push((a.min(b)..a.max(b), root_depth(&mut rng, &s, k)));
        }
        let doubts = rng.uniform() < 0.5;
        let options = SolveOptions { pixels_per_unit: ppu, segment_scales, root, smoothing, doubts };
        solve_and_export(&s, &obs, &t, &index, &options, bvh_fps)?;
    }
}

/// A keypoints file for the human skeleton: `header` fields, then frames of `(index, extra,
/// joints)`.
fn keypoints(header: &str, frames: &[(&str, &str)]) -> String {
    let frames: Vec<String> = frames
        .iter()
        .map(|(head, joints)| format!("    {{{head}, \"joints\": {{{joints}}}}}"))
        .collect();
    format!(
        "{{\n  \"format\": \"celcap-keypoints/1\",{header}\n  \"frames\": [\n{}\n  ]\n}}\n",
        frames.join(",\n")
    )
}

const POSE: &str = r#""Hips": [500, 500], "Spine": [500, 440], "Chest": [502, 380], "Neck": [503, 330], "Nose": [510, 300], "HeadTop": [505, 230], "LeftHip": [540, 510], "LeftKnee": [545, 640], "RightHip": [460, 510], "RightKnee": [455, 640]"#;

/// Keypoints files with hostile numbers through every command that reads them: exit 2 naming the
/// file (and the line, for numbers the file cannot hold), or outputs whose every number is finite.
#[test]
fn hostile_numbers_in_keypoints_files_through_the_command_line() {
    let huge = POSE
        .replace("[500, 500]", "[1.7e308, -1.7e308]")
        .replace("[505, 230]", "[-1.7e308, 1e300]");
    let coincident = POSE
        .split(", \"")
        .map(|kv| {
            let name = kv.trim_start_matches('"').split('"').next().unwrap();
            format!("\"{name}\": [7, 7]")
        })
        .collect::<Vec<_>>()
        .join(", ");
    // (name, text, refused at a line of the file)
    let cases: Vec<(&str, String, bool)> = vec![
        (
            "overflow.json",
            keypoints(
                "",
                &[("\"index\": 0", &POSE.replace("500, 440", "1e999, 440"))],
            ),
            true,
        ),
        (
            "nan.json",
            keypoints(
                "",
                &[("\"index\": 0", &POSE.replace("500, 440", "NaN, 440"))],
            ),
            true,
        ),
        (
            "infinity.json",
            keypoints(
                "",
                &[("\"index\": 0", &POSE.replace("500, 440", "-Infinity, 440"))],
            ),
            true,
        ),
        (
            "negative_width.json",
            keypoints(
                "\n  \"image_size\": [-1920, 1080],",
                &[("\"index\": 0", POSE)],
            ),
            true,
        ),
        (
            "zero_height.json",
            keypoints("\n  \"image_size\": [1920, 0],", &[("\"index\": 0", POSE)]),
            true,
        ),
        (
            "overflow_ppu.json",
            keypoints("\n  \"pixels_per_unit\": 1e400,", &[("\"index\": 0", POSE)]),
            true,
        ),
        (
            "zero_fps.json",
            keypoints("\n  \"fps\": 0,", &[("\"index\": 0", POSE)]),
            true,
        ),
        (
            "overflow_time.json",
            keypoints("", &[("\"index\": 0, \"time\": -1e309", POSE)]),
            true,
        ),
        (
            "huge_coordinates.json",
            keypoints("", &[("\"index\": 0", &huge), ("\"index\": 1", POSE)]),
            false,
        ),
        (
            "tiny_ppu.json",
            keypoints(
                "\n  \"pixels_per_unit\": 1e-300,",
                &[("\"index\": 0", POSE), ("\"index\": 1", POSE)],
            ),
            false,
        ),
        (
            "huge_ppu.json",
            keypoints("\n  \"pixels_per_unit\": 1e300,", &[("\"index\": 0", POSE)]),
            false,
        ),
        (
            "subnormal_fps.json",
            keypoints(
                "\n  \"fps\": 5e-324,",
                &[("\"index\": 0", POSE), ("\"index\": 3", POSE)],
            ),
            false,
        ),
        (
            "huge_fps.json",
            keypoints(
                "\n  \"fps\": 1e308,",
                &[("\"index\": 0", POSE), ("\"index\": 2", POSE)],
            ),
            false,
        ),
        (
            "huge_index.json",
            keypoints(
                "",
                &[
                    ("\"index\": 0", POSE),
                    ("\"index\": 18446744073709551615", POSE),
                ],
            ),
            false,
        ),
        (
            "huge_times.json",
            keypoints(
                "",
                &[
                    ("\"index\": 0, \"time\": -1.7e308", POSE),
                    ("\"index\": 1, \"time\": 1.7e308", POSE),
                ],
            ),
            false,
        ),
        (
            "coincident.json",
            keypoints("", &[("\"index\": 0", &coincident)]),
            false,
        ),
    ];
    let human = load_skeleton("human").unwrap();
    for (name, text, at_a_line) in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join(name);
        std::fs::write(&input, &text).unwrap();
        for out_name in ["out.json", "out.bvh", "out.glb", "out.gltf", "out.gif"] {
            let out = dir.path().join(out_name);
            let mut cmd = assert_cmd::Command::cargo_bin("celcap").unwrap();
            match out_name {
                "out.json" => cmd.arg("solve"),
                "out.gif" => cmd.args(["render", "--size", "48x48"]),
                _ => cmd.args(["export", "--quiet"]),
            };
            let o = cmd
                .arg(&input)
                .args(["--skeleton", "human", "-o"])
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            let what = format!(
                "{name} -> {out_name}: exit {:?}, stderr: {err}",
                o.status.code()
            );
            assert!(!err.contains("panicked"), "{what}");
            match o.status.code() {
                Some(2) => {
                    assert!(err.contains(name), "{what}: the message names the file");
                    if at_a_line {
                        assert!(
                            err.contains(", line "),
                            "{what}: the message names the line"
                        );
                    }
                    assert!(!out.exists(), "{what}: nothing is written");
                    continue;
                }
                Some(0) => assert!(!at_a_line, "{what}: should be refused"),
                _ => panic!("{what}"),
            }
            let bytes = std::fs::read(&out).unwrap();
            let text = String::from_utf8_lossy(&bytes);
            match out_name {
                "out.json" => check_positions(&human, &text).unwrap(),
                "out.bvh" => check_bvh(&human, &text, None).unwrap(),
                "out.glb" => check_glb(&bytes).unwrap(),
                "out.gltf" => {
                    let bin = std::fs::read(dir.path().join("out.bin")).unwrap();
                    let g = gltf::Gltf::from_slice(&bytes).unwrap();
                    check_gltf(g, &bin, &text).unwrap();
                }
                _ => assert!(bytes.starts_with(b"GIF8"), "{what}"),
            }
        }
    }
}
