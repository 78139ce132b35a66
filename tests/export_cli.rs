//! `celcap export` end to end: files written, read back, bad input refused (exit 2, nothing
//! overwritten), and, where the tools are installed, the Khronos glTF validator (0 errors) and
//! Blender's importers (every joint, every frame). In CI (`CI` set) the validator must be there.

use std::path::{Path, PathBuf};
use std::process::Command as Proc;

use assert_cmd::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn celcap() -> Command {
    Command::cargo_bin("celcap").unwrap()
}

const SKEL: &str = "tests/data/jumping_jacks.bvh";
const KP: &str = "sessions/example-keypoints.json";

fn export(out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    celcap()
        .current_dir(root())
        .args(["export", KP, "--skeleton", SKEL, "-o"])
        .arg(out)
        .args(extra)
        .assert()
}

fn frames_in_keypoints() -> usize {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join(KP)).unwrap()).unwrap();
    v["frames"].as_array().unwrap().len()
}

#[test]
fn exports_bvh_gltf_glb_and_positions() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["m.bvh", "m.gltf", "m.glb", "m.json"] {
        export(&dir.path().join(name), &["--quiet"]).success();
    }
    assert!(dir.path().join("m.bin").is_file(), "the .gltf's buffer");
    let bvh = std::fs::read_to_string(dir.path().join("m.bvh")).unwrap();
    let back = celcap::skeleton::bvh::parse(&bvh, "m").unwrap();
    assert_eq!(back.skeleton.len(), 31);
    assert_eq!(back.frame_count(), frames_in_keypoints());
    let gltf = std::fs::read_to_string(dir.path().join("m.gltf")).unwrap();
    assert!(gltf.contains("\"uri\": \"m.bin\""));
    let glb = std::fs::read(dir.path().join("m.glb")).unwrap();
    let g = gltf::Gltf::from_slice(&glb).unwrap();
    assert_eq!(g.document.skins().next().unwrap().joints().count(), 31);
    assert_eq!(g.document.animations().count(), 1);
    // --format wins over the extension.
    export(&dir.path().join("x.out"), &["--format", "bvh", "--quiet"]).success();
    assert!(std::fs::read_to_string(dir.path().join("x.out"))
        .unwrap()
        .starts_with("HIERARCHY"));
}

#[test]
fn drives_an_obj_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // A thin column of quads down the figure's front: bound to the spine and legs by proximity.
    let mut obj = String::new();
    for k in 0..20 {
        let y = -18.0 + 2.0 * k as f64;
        obj.push_str(&format!("v -0.5 {y} 0.5\nv 0.5 {y} 0.5\n"));
    }
    for k in 0..19 {
        let a = 2 * k + 1;
        obj.push_str(&format!("f {} {} {} {}\n", a, a + 1, a + 3, a + 2));
    }
    let mesh = dir.path().join("column.obj");
    std::fs::write(&mesh, obj).unwrap();
    let out = dir.path().join("m.glb");
    export(&out, &["--mesh", mesh.to_str().unwrap(), "--quiet"]).success();
    let glb = std::fs::read(&out).unwrap();
    let g = gltf::Gltf::from_slice(&glb).unwrap();
    let m = g.document.meshes().next().unwrap();
    let prim = m.primitives().next().unwrap();
    let blob = g.blob.clone().unwrap();
    let r = prim.reader(|_| Some(&blob[..]));
    assert_eq!(r.read_positions().unwrap().count(), 40);
    let joints: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    let used: std::collections::BTreeSet<u16> = joints.iter().map(|j| j[0]).collect();
    assert!(used.len() >= 3, "bound to several bones: {used:?}");
    validate(&[&out]);
}

#[test]
fn bad_meshes_and_arguments_are_refused_without_touching_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.glb");
    std::fs::write(&out, b"precious").unwrap();
    let cases: Vec<(&str, &[u8])> = vec![
        ("bad.obj", b"v 0 0 0\nf 1 2 3\n"),
        ("empty.obj", b""),
        ("bad.glb", b"glTF\x02\0\0\0garbage"),
        ("mesh.txt", b"hello"),
    ];
    for (name, bytes) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let a = export(&out, &["--mesh", p.to_str().unwrap()]).code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains(name), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    export(&out, &["--fps", "-3"]).code(2);
    export(&dir.path().join("x.unknown"), &[]).code(2);
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
}

/// Where gltf-validator is installed: `GLTF_VALIDATOR_NODE_PATH`, or `target/npm-tools`
/// (`.ci/npm-tools.sh` installs it there).
fn validator_path() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("GLTF_VALIDATOR_NODE_PATH").map(PathBuf::from),
        Some(root().join("target/npm-tools/node_modules")),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|p| p.join("gltf-validator").is_dir())
}

fn validate(files: &[&Path]) {
    let Some(node_path) = validator_path() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI: gltf-validator is not installed (.ci/npm-tools.sh)"
        );
        eprintln!("skipped: gltf-validator not installed (run .ci/npm-tools.sh)");
        return;
    };
    let out = Proc::new("node")
        .arg(root().join("scripts/gltf-validate.js"))
        .args(files)
        .env("NODE_PATH", node_path)
        .output()
        .expect("node");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}");
    assert!(out.status.success(), "validator: {text}");
    for f in files {
        assert!(
            text.contains(&format!("{}: 0 errors", f.display())),
            "{text}"
        );
    }
}

#[test]
fn khronos_validator_reports_no_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (gltf, glb) = (dir.path().join("m.gltf"), dir.path().join("m.glb"));
    export(&gltf, &["--quiet"]).success();
    export(&glb, &["--quiet"]).success();
    validate(&[&gltf, &glb]);
    // A rigged glTF as the skeleton, driving its own mesh.
    let again = dir.path().join("again.glb");
    celcap()
        .current_dir(root())
        .args(["export", KP, "--skeleton"])
        .arg(&glb)
        .arg("-o")
        .arg(&again)
        .arg("--quiet")
        .assert()
        .success();
    validate(&[&again]);
    // A text glTF (+ .bin) as the skeleton too.
    let third = dir.path().join("third.gltf");
    celcap()
        .current_dir(root())
        .args(["export", KP, "--skeleton"])
        .arg(&gltf)
        .arg("-o")
        .arg(&third)
        .arg("--quiet")
        .assert()
        .success();
    validate(&[&third]);
}

/// Blender 3.4 imports the BVH and the GLB with every joint and every frame (when installed).
#[test]
fn blender_imports_bvh_and_glb() {
    let found = Proc::new("blender")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!("skipped: blender not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = frames_in_keypoints().to_string();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join(KP)).unwrap()).unwrap();
    let fps = v["fps"].as_f64().unwrap().to_string();
    for name in ["m.bvh", "m.glb"] {
        let out = dir.path().join(name);
        export(&out, &["--quiet"]).success();
        let run = Proc::new("blender")
            .args(["-b", "--factory-startup", "--python"])
            .arg(root().join("scripts/blender-check.py"))
            .arg("--")
            .arg(&out)
            .args(["31", &frames, &fps])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&run.stdout);
        if run.status.code() == Some(3) {
            eprintln!("skipped {name}: {text}");
            continue;
        }
        let line = text
            .lines()
            .filter(|l| l.contains("CELCAP-CHECK"))
            .collect::<Vec<_>>();
        assert!(
            run.status.success() && text.contains("CELCAP-CHECK ok"),
            "{name}: {line:?}\n{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
}

/// A YAML plugin that names its character's OBJ (`mesh:`, relative to the plugin file): the GLB
/// drives that mesh, bound to the plugin's bones.
#[test]
fn a_plugins_own_obj_mesh_is_driven() {
    use celcap::formats::keypoints::KeypointsFile;
    use celcap::solve::OrbitCamera;
    use celcap::synth::{observe, Rng, View};
    let dir = tempfile::tempdir().unwrap();
    let yaml = std::fs::read_to_string(root().join("skeleton_plugins/human.yaml")).unwrap();
    let yaml = yaml.replace("id: human", "id: my-human") + "\nmesh: body.obj\n";
    let plugin = dir.path().join("my-human.yaml");
    std::fs::write(&plugin, yaml).unwrap();
    let skel = celcap::skeleton::load_skeleton(plugin.to_str().unwrap()).unwrap();
    assert_eq!(skel.mesh.as_deref(), Some("body.obj"));
    // A small box at every joint of the rest pose: the character's "mesh".
    let rest = skel.rest_positions();
    let mut obj = String::new();
    for (k, p) in rest.iter().enumerate() {
        for c in 0..8 {
            let d = |bit: usize| if c & bit != 0 { 0.02 } else { -0.02 };
            obj.push_str(&format!("v {} {} {}\n", p.x + d(1), p.y + d(2), p.z + d(4)));
        }
        let b = 8 * k + 1;
        for f in [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ] {
            obj.push_str(&format!(
                "f {} {} {} {}\n",
                b + f[0],
                b + f[1],
                b + f[2],
                b + f[3]
            ));
        }
    }
    std::fs::write(dir.path().join("body.obj"), obj).unwrap();
    // Clicks of the rest pose, seen from the front, two frames.
    let view = View {
        camera: OrbitCamera::new(0.0, 0.0),
        pixels_per_unit: 300.0,
        center: glam::DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(1);
    let frames: Vec<_> = (0..2)
        .map(|_| observe(&skel, &rest, &view, 0.0, &mut rng))
        .collect();
    let kp = KeypointsFile::from_observations(&skel, &frames, Some(24.0), Some(300.0));
    let input = dir.path().join("kp.json");
    std::fs::write(&input, kp.to_json()).unwrap();
    let out = dir.path().join("m.glb");
    celcap()
        .args(["export"])
        .arg(&input)
        .arg("--skeleton")
        .arg(&plugin)
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    let glb = std::fs::read(&out).unwrap();
    let g = gltf::Gltf::from_slice(&glb).unwrap();
    let prim = g
        .document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let blob = g.blob.clone().unwrap();
    let r = prim.reader(|_| Some(&blob[..]));
    assert_eq!(r.read_positions().unwrap().count(), 8 * skel.len());
    validate(&[&out]);
}
