//! Exports checked by reading them back: every BVH with bvh_anim (through the skeleton's BVH
//! reader), every glTF/GLB with the gltf crate, and forward kinematics of what was read compared
//! with the solved 3D joints.

#![allow(clippy::needless_range_loop)]

use celcap::export::{self, bvh as bvh_out, gltf as gltf_out, mesh, Motion};
use celcap::skeleton::{bvh, load_skeleton, Skeleton};
use celcap::solve::{solve_observations, FramePose, OrbitCamera, SolveOptions};
use celcap::synth::{observe, Rng, View};
use glam::{DQuat, DVec2, DVec3, Quat, Vec3};

fn data(file: &str) -> String {
    format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"))
}

/// A solved shot of `worlds` seen from (yaw, pitch) with exact clicks and bits.
fn solve(skel: &Skeleton, worlds: &[Vec<DVec3>], times: &[f64], noise: f64) -> Vec<FramePose> {
    let span = skel.rest_span();
    let ppu = 500.0 / span;
    let view = View {
        camera: OrbitCamera::new(25.0, 10.0),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(7);
    let obs: Vec<_> = worlds
        .iter()
        .map(|w| observe(skel, w, &view, noise, &mut rng))
        .collect();
    let options = SolveOptions {
        pixels_per_unit: Some(ppu),
        ..Default::default()
    };
    solve_observations(skel, &obs, times, &options)
        .unwrap()
        .solution
        .poses
}

fn mocap(file: &str, step: usize) -> (Skeleton, Vec<Vec<DVec3>>, Vec<f64>, f64) {
    let src = std::fs::read_to_string(data(file)).unwrap();
    let d = bvh::parse(&src, file).unwrap();
    let frames: Vec<usize> = (0..d.frame_count()).step_by(step).collect();
    let worlds = frames.iter().map(|&f| d.world_positions(f)).collect();
    let times = frames.iter().map(|&f| f as f64 * d.frame_time).collect();
    (d.skeleton.clone(), worlds, times, 1.0 / d.frame_time)
}

/// Largest distance between the solved joints and `fk` over every frame, relative to the span.
fn worst(skel: &Skeleton, poses: &[FramePose], fk: impl Fn(usize) -> Vec<DVec3>) -> f64 {
    let mut worst: f64 = 0.0;
    for (f, pose) in poses.iter().enumerate() {
        let p = fk(f);
        for (j, s) in pose.joints.iter().enumerate() {
            worst = worst.max(s.unwrap().distance(p[j]));
        }
    }
    worst / skel.rest_span()
}

fn bvh_roundtrip(skel: &Skeleton, poses: &[FramePose], times: &[f64], fps: f64) -> f64 {
    let motion = Motion::from_poses(skel, poses, times);
    let text = export::bvh_text(skel, &motion, fps, &mut |_| {}).unwrap();
    let back = bvh::parse(&text, "back").unwrap();
    assert!(back.motion_error.is_none(), "{:?}", back.motion_error);
    assert_eq!(back.skeleton.len(), skel.len(), "every joint");
    let names: Vec<&str> = back
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let want: Vec<&str> = skel.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, want);
    assert!((back.frame_time - 1.0 / fps).abs() < 1e-6);
    // One BVH frame per 1/fps from the first key to the last: key frame k is BVH frame
    // (t_k - t_0) * fps.
    let expected = ((times[times.len() - 1] - times[0]) * fps + 1e-6).floor() as usize + 1;
    assert_eq!(back.frame_count(), expected);
    worst(skel, poses, |f| {
        let k = ((times[f] - times[0]) * fps).round() as usize;
        back.world_positions(k)
    })
}

#[test]
fn bvh_export_reproduces_the_solve_on_real_motion() {
    for file in ["jumping_jacks.bvh", "dab.bvh", "zombie.bvh"] {
        let (skel, worlds, times, fps) = mocap(file, 1);
        let poses = solve(&skel, &worlds, &times, 0.0);
        let err = bvh_roundtrip(&skel, &poses, &times, fps);
        assert!(err < 1e-5, "{file}: worst joint error {err} of the span");
    }
}

#[test]
fn bvh_export_fills_in_betweens_of_key_frames() {
    let (skel, worlds, times, fps) = mocap("jumping_jacks.bvh", 4);
    let poses = solve(&skel, &worlds, &times, 0.0);
    let err = bvh_roundtrip(&skel, &poses, &times, fps);
    assert!(err < 1e-5, "worst joint error {err} of the span");
    // The in-between frames lie between their neighbours, not at rest.
    let motion = Motion::from_poses(&skel, &poses, &times);
    let sampled = motion.resample(fps, 1 << 20).unwrap();
    assert_eq!(sampled.frames(), (poses.len() - 1) * 4 + 1);
    let mid = sampled.world_positions(&skel, 2);
    let (a, b) = (
        motion.world_positions(&skel, 0),
        motion.world_positions(&skel, 1),
    );
    for j in 0..skel.len() {
        let gap = a[j].distance(b[j]);
        assert!(mid[j].distance(a[j]) <= gap + 1e-6 * skel.rest_span());
    }
}

/// Random poses of a YAML skeleton (joints with several children, zero-length bones, ...).
fn random_motion(skel: &Skeleton, frames: usize) -> Vec<Vec<DVec3>> {
    let mut rng = Rng::new(3);
    let n = skel.len();
    let mut base: Vec<DQuat> = (0..n)
        .map(|_| DQuat::from_scaled_axis(DVec3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 0.4))
        .collect();
    let mut out = Vec::new();
    for f in 0..frames {
        for q in base.iter_mut() {
            *q = (*q
                * DQuat::from_scaled_axis(
                    DVec3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 0.05,
                ))
            .normalize();
        }
        let m = Motion {
            joints: n,
            times: vec![0.0],
            root: vec![DVec3::new(0.01 * f as f64, 0.0, 0.0)],
            local: base.clone(),
        };
        out.push(m.world_positions(skel, 0));
    }
    out
}

#[test]
fn bvh_export_of_every_embedded_skeleton() {
    for id in ["human", "cartoon", "pikachu"] {
        let skel = load_skeleton(id).unwrap();
        let worlds = random_motion(&skel, 40);
        let times: Vec<f64> = (0..worlds.len()).map(|i| i as f64 / 24.0).collect();
        let poses = solve(&skel, &worlds, &times, 0.0);
        let err = bvh_roundtrip(&skel, &poses, &times, 24.0);
        assert!(err < 1e-5, "{id}: worst joint error {err} of the span");
    }
}

#[test]
fn bvh_export_with_noisy_clicks_stays_close() {
    let (skel, worlds, times, fps) = mocap("zombie.bvh", 2);
    let poses = solve(&skel, &worlds, &times, 1.5);
    let err = bvh_roundtrip(&skel, &poses, &times, fps);
    // Noisy solves are not rigid: the fit spreads the misfit; it stays small.
    assert!(err < 0.05, "worst joint error {err} of the span");
}

/// Forward kinematics of a glTF read back with the gltf crate, at its k-th key time.
struct GltfBack {
    parents: Vec<Option<usize>>,
    offsets: Vec<Vec3>,
    rotations: Vec<Vec<Quat>>,
    root: Vec<Vec3>,
    times: Vec<f32>,
}

fn read_gltf(bytes: &[u8], skel: &Skeleton) -> GltfBack {
    let (doc, buffers, _) = gltf_import(bytes);
    let n = skel.len();
    let skin = doc.skins().next().expect("a skin");
    assert_eq!(skin.joints().count(), n, "every joint in the skin");
    let mut parents = vec![None; doc.nodes().count()];
    for node in doc.nodes() {
        for c in node.children() {
            parents[c.index()] = Some(node.index());
        }
    }
    let offsets = doc
        .nodes()
        .take(n)
        .map(|node| Vec3::from(node.transform().decomposed().0))
        .collect();
    for (j, node) in doc.nodes().take(n).enumerate() {
        assert_eq!(node.name(), Some(skel.name(j)));
    }
    let anim = doc.animations().next().expect("an animation");
    let mut rotations = vec![Vec::new(); n];
    let mut root = Vec::new();
    let mut times = Vec::new();
    for ch in anim.channels() {
        assert_eq!(
            ch.sampler().interpolation(),
            gltf::animation::Interpolation::Linear
        );
        let r = ch.reader(|b| Some(&buffers[b.index()][..]));
        times = r.read_inputs().unwrap().collect();
        match r.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(q) => {
                rotations[ch.target().node().index()] =
                    q.into_f32().map(Quat::from_array).collect();
            }
            gltf::animation::util::ReadOutputs::Translations(t) => {
                assert_eq!(ch.target().node().index(), 0);
                root = t.map(Vec3::from).collect();
            }
            _ => panic!("unexpected channel"),
        }
    }
    assert!(rotations.iter().all(|r| r.len() == times.len()));
    GltfBack {
        parents: parents[..n].to_vec(),
        offsets,
        rotations,
        root,
        times,
    }
}

fn gltf_import(bytes: &[u8]) -> (gltf::Document, Vec<Vec<u8>>, ()) {
    let g = gltf::Gltf::from_slice(bytes).unwrap();
    let blob = g.blob.clone();
    let buffers = g
        .document
        .buffers()
        .map(|b| match b.source() {
            gltf::buffer::Source::Bin => blob.clone().unwrap(),
            gltf::buffer::Source::Uri(_) => panic!("use the GLB here"),
        })
        .collect();
    (g.document, buffers, ())
}

impl GltfBack {
    fn world(&self, k: usize) -> Vec<DVec3> {
        let n = self.offsets.len();
        let mut rot = vec![Quat::IDENTITY; n];
        let mut pos = vec![Vec3::ZERO; n];
        for j in 0..n {
            match self.parents[j] {
                None => {
                    rot[j] = self.rotations[j][k];
                    pos[j] = self.root[k];
                }
                Some(p) => {
                    rot[j] = rot[p] * self.rotations[j][k];
                    pos[j] = pos[p] + rot[p] * self.offsets[j];
                }
            }
        }
        pos.into_iter().map(|p| p.as_dvec3()).collect()
    }
}

#[test]
fn glb_export_reproduces_the_solve() {
    let (skel, worlds, times, _) = mocap("dab.bvh", 2);
    let poses = solve(&skel, &worlds, &times, 0.0);
    let motion = Motion::from_poses(&skel, &poses, &times);
    let m = mesh::generated(&skel);
    let (root, bin) = gltf_out::build(&skel, &motion, &m, gltf_out::BufferUri::Glb, &mut |_| {});
    let glb = gltf_out::to_glb(&root, bin).unwrap();
    let back = read_gltf(&glb, &skel);
    assert_eq!(back.times.len(), poses.len());
    for (k, t) in back.times.iter().enumerate() {
        assert!((*t as f64 - (times[k] - times[0])).abs() < 1e-5);
    }
    let err = worst(&skel, &poses, |f| back.world(f));
    assert!(err < 1e-5, "worst joint error {err} of the span");
}

#[test]
fn rigged_gltf_is_a_skeleton_plugin_and_drives_its_own_mesh() {
    let (skel, worlds, times, _) = mocap("jumping_jacks.bvh", 10);
    let poses = solve(&skel, &worlds, &times, 0.0);
    let motion = Motion::from_poses(&skel, &poses, &times);
    let m = mesh::generated(&skel);
    let (root, bin) = gltf_out::build(&skel, &motion, &m, gltf_out::BufferUri::Glb, &mut |_| {});
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rig.glb");
    std::fs::write(&path, gltf_out::to_glb(&root, bin).unwrap()).unwrap();
    let rig = load_skeleton(path.to_str().unwrap()).unwrap();
    assert_eq!(rig.len(), skel.len());
    let (a, b) = (rig.rest_positions(), skel.rest_positions());
    for j in 0..skel.len() {
        let k = rig.index_of(skel.name(j)).unwrap();
        assert!(a[k].distance(b[j]) < 1e-5, "{}", skel.name(j));
    }
    assert_eq!(rig.mesh.as_deref(), Some("rig.glb"));
    let own = mesh::from_gltf(&path, &rig).unwrap();
    assert_eq!(own.positions.len(), m.positions.len());
    assert_eq!(own.indices.len(), m.indices.len());
    for (w, j) in own.weights.iter().zip(&own.joints) {
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(j.iter().all(|&j| (j as usize) < rig.len()));
    }
}

#[test]
fn hostile_gltf_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let bad_target = r#"{"asset":{"version":"2.0"},"nodes":[{"name":"a"}],
        "skins":[{"joints":[0]}],
        "animations":[{"channels":[{"sampler":0,"target":{"node":99,"path":"rotation"}}],
          "samplers":[{"input":0,"output":0}]}],
        "accessors":[{"count":1,"componentType":5126,"type":"SCALAR"}]}"#;
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("target.gltf", bad_target.as_bytes().to_vec()),
        ("empty.glb", Vec::new()),
        ("garbage.glb", b"glTF\x02\0\0\0\xff\xff\xff\xff garbage".to_vec()),
        ("noskin.gltf", br#"{"asset":{"version":"2.0"},"nodes":[{}]}"#.to_vec()),
        (
            "cycle.gltf",
            br#"{"asset":{"version":"2.0"},"nodes":[{"children":[1]},{"children":[0]}],"skins":[{"joints":[0,1]}]}"#
                .to_vec(),
        ),
        (
            "escape.gltf",
            br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../../etc/passwd","byteLength":4}],"nodes":[{}],"skins":[{"joints":[0]}]}"#
                .to_vec(),
        ),
    ];
    // A skin with more joints than a skeleton may have.
    let many = 5000;
    let nodes = vec!["{}"; many].join(",");
    let joints = (0..many)
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let huge = format!(
        r#"{{"asset":{{"version":"2.0"}},"nodes":[{nodes}],"skins":[{{"joints":[{joints}]}}]}}"#
    );
    let mut cases = cases;
    cases.push(("huge.gltf", huge.into_bytes()));
    for (name, bytes) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let r = load_skeleton(p.to_str().unwrap());
        if name == "cycle.gltf" {
            // A cycle of nodes is refused by the reader or by the skeleton's own checks.
            assert!(r.is_err(), "{name}");
            continue;
        }
        let e = r.expect_err(name);
        assert_eq!(e.exit_code(), 2, "{name}: {e}");
        assert!(e.to_string().contains(name), "{name}: {e}");
    }
}

#[test]
fn fixed_point_bvh_numbers_read_back() {
    let skel = load_skeleton("human").unwrap();
    let motion = Motion {
        joints: skel.len(),
        times: vec![0.0],
        root: vec![DVec3::new(-1234.5678901, 1e-9, 0.5)],
        local: vec![DQuat::IDENTITY; skel.len()],
    };
    let text = bvh_out::write_bvh(&skel, &motion, 1.0 / 30.0);
    let back = bvh::parse(&text, "x").unwrap();
    let p = back.world_positions(0);
    // bvh_anim keeps f32: about 7 significant digits.
    assert!((p[0] - motion.root[0]).length() < 1e-3, "{:?}", p[0]);
    assert!(text.contains("-1234.567890 0.000000 0.500000"));
}

/// The capture's own local rotation of every joint in a frame, from its channels.
fn source_rotations(d: &bvh::BvhData, f: usize) -> Vec<DQuat> {
    use celcap::skeleton::bvh::Channel;
    (0..d.skeleton.len())
        .map(|j| {
            let mut q = DQuat::IDENTITY;
            for &(c, k) in &d.channels[j] {
                let v = d.frames[f][k].to_radians();
                q *= match c {
                    Channel::RotX => DQuat::from_rotation_x(v),
                    Channel::RotY => DQuat::from_rotation_y(v),
                    Channel::RotZ => DQuat::from_rotation_z(v),
                    _ => DQuat::IDENTITY,
                };
            }
            q
        })
        .collect()
}

/// Twist kept minimal and continuous: a joint with one child bone turns by a pure swing (no twist
/// about its rest bone); from one frame to the next no joint turns much more than the capture's
/// joint and its ancestors do together (our parent frames differ from the capture's by their
/// twist, so not exactly), and quaternions keep their hemisphere.
#[test]
fn rotations_are_continuous_from_frame_to_frame() {
    for file in ["jumping_jacks.bvh", "dab.bvh", "zombie.bvh"] {
        let src = std::fs::read_to_string(data(file)).unwrap();
        let d = bvh::parse(&src, file).unwrap();
        let (skel, worlds, times, _) = mocap(file, 1);
        let poses = solve(&skel, &worlds, &times, 0.0);
        let motion = Motion::from_poses(&skel, &poses, &times);
        let mut prev_src = source_rotations(&d, 0);
        for f in 1..motion.frames() {
            let cur_src = source_rotations(&d, f);
            let (a, b) = (motion.rotations(f - 1), motion.rotations(f));
            for j in 0..skel.len() {
                assert!(a[j].dot(b[j]) >= 0.0, "{file}: sign flip at frame {f}");
                let ours = a[j].angle_between(b[j]).to_degrees();
                let mut theirs = 0.0f64;
                let mut k = Some(j);
                while let Some(i) = k {
                    theirs += prev_src[i].angle_between(cur_src[i]).to_degrees();
                    k = skel.parent(i);
                }
                let kids: Vec<usize> = skel.children(j).collect();
                if kids.len() == 1 && skel.joints[kids[0]].offset.length() > 1e-9 {
                    let (axis, angle) = b[j].to_axis_angle();
                    let rest = skel.joints[kids[0]].offset.normalize();
                    assert!(
                        angle < 1e-9 || axis.dot(rest).abs() < 1e-6,
                        "{file} frame {f} {}: twists",
                        skel.name(j)
                    );
                }
                assert!(
                    ours <= 1.5 * theirs + 2.0,
                    "{file} frame {f} {}: turns {ours:.1} deg, the capture {theirs:.1}",
                    skel.name(j)
                );
            }
            prev_src = cur_src;
        }
    }
}
