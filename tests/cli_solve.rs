//! The `celcap solve` command as a pipeline uses it.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn celcap() -> Command {
    Command::cargo_bin("celcap").unwrap()
}

/// `celcap bench-accuracy` with these arguments, run from the crate's root.
fn bench_accuracy(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_celcap"))
        .arg("bench-accuracy")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// The mean error (mm) on the last row of a successful `bench-accuracy` run.
fn bench_mean(out: &std::process::Output) -> f64 {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let row = text.lines().last().unwrap().to_string();
    row.split_whitespace().nth(3).unwrap().parse().unwrap()
}

#[test]
fn solves_the_bundled_example_with_every_frame_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    celcap()
        .args([
            "solve",
            "sessions/example-keypoints.json",
            "--skeleton",
            "tests/data/jumping_jacks.bvh",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains("0 bones clamped"));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let input: Value =
        serde_json::from_str(&std::fs::read_to_string("sessions/example-keypoints.json").unwrap())
            .unwrap();
    assert_eq!(v["format"], "celcap-positions/1");
    assert_eq!(v["units"], "skeleton");
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), input["frames"].as_array().unwrap().len());
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["index"], i);
        assert_eq!(f["joints"].as_object().unwrap().len(), 31);
    }
}

/// `-` reads the keypoints from standard input: the same answer as from the file, and bad
/// input named as `-` with its line and column, exit 2, no panic.
#[test]
fn keypoints_on_standard_input_solve_as_from_the_file() {
    let args = ["--skeleton", "tests/data/jumping_jacks.bvh"];
    let from_file = celcap()
        .args(["solve", "sessions/example-keypoints.json"])
        .args(args)
        .assert()
        .success();
    let piped = celcap()
        .args(["solve", "-"])
        .args(args)
        .write_stdin(std::fs::read("sessions/example-keypoints.json").unwrap())
        .assert()
        .success();
    assert_eq!(piped.get_output().stdout, from_file.get_output().stdout);
    celcap()
        .args(["solve", "-"])
        .args(args)
        .write_stdin("{\n  \"format\": \"celcap-keypoints/1\",\n  \"frames\": 3\n}")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("celcap: -, line 3"))
        .stderr(predicate::str::contains("panicked").not());
}

#[test]
fn unclicked_joints_and_their_children_are_null() {
    let dir = tempfile::tempdir().unwrap();
    let kp = dir.path().join("k.json");
    std::fs::write(
        &kp,
        r#"{"format":"celcap-keypoints/1","pixels_per_unit":100,
            "frames":[{"index":0,"joints":{"Hips":[500,500],"Spine":[500,488]}},
                      {"index":1,"joints":{"Hips":[500,500],"Chest":[500,470]}}]}"#,
    )
    .unwrap();
    let out = celcap()
        .args(["solve"])
        .arg(&kp)
        .args(["--skeleton", "human"])
        .assert()
        .success();
    let v: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let f0 = &v["frames"][0]["joints"];
    assert!(f0["Spine"].is_array());
    assert!(f0["Chest"].is_null() && f0["LeftHip"].is_null());
    // Chest is clicked in frame 1 but its parent Spine is not: both absent.
    let f1 = &v["frames"][1]["joints"];
    assert!(f1["Spine"].is_null() && f1["Chest"].is_null());
    let text = std::str::from_utf8(&out.get_output().stdout).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"));
}

#[test]
fn a_wrong_type_exits_2_naming_the_file_and_keeps_the_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let kp = dir.path().join("bad.json");
    std::fs::write(&kp, "{\"format\":\"celcap-keypoints/1\",\n\"frames\":[{\"index\":0,\"joints\":{\"Hips\":[1,\"x\"]}}]}").unwrap();
    let out = dir.path().join("out.json");
    std::fs::write(&out, "precious").unwrap();
    celcap()
        .arg("solve")
        .arg(&kp)
        .args(["--skeleton", "human", "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.json").and(predicate::str::contains("line 2")));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
}

#[test]
fn usage_errors_exit_2() {
    celcap()
        .args(["solve", "nope.json", "--skeleton", "human"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nope.json"));
    celcap()
        .args(["solve", "sessions/example-keypoints.json"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--skeleton"));
    celcap()
        .args([
            "solve",
            "sessions/example-keypoints.json",
            "--skeleton",
            "nobody",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown skeleton 'nobody'"));
    let dir = tempfile::tempdir().unwrap();
    let kp = dir.path().join("other.json");
    std::fs::write(&kp, r#"{"format":"celcap-keypoints/1","frames":[{"index":0,"joints":{"nose":[1,2],"tail":[3,4]}}]}"#).unwrap();
    celcap()
        .arg("solve")
        .arg(&kp)
        .args(["--skeleton", "human"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no joint name matches"));
    celcap().args(["frobnicate"]).assert().code(2);
    celcap()
        .args([
            "solve",
            "sessions/example-keypoints.json",
            "--skeleton",
            "tests/data/jumping_jacks.bvh",
            "--root-depth",
            "contact:Nope",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no joint 'Nope'"));
}

#[test]
fn root_depth_strategies_run() {
    for r in ["manual:1.5", "contact:LeftToe", "velocity", "scale:100"] {
        celcap()
            .args([
                "solve",
                "sessions/example-keypoints.json",
                "--skeleton",
                "tests/data/jumping_jacks.bvh",
                "--root-depth",
                r,
            ])
            .assert()
            .success();
    }
}

#[cfg(unix)]
#[test]
fn writing_to_dev_null_leaves_it_a_device() {
    use std::os::unix::fs::FileTypeExt;
    celcap()
        .args([
            "solve",
            "sessions/example-keypoints.json",
            "--skeleton",
            "tests/data/jumping_jacks.bvh",
            "-o",
            "/dev/null",
        ])
        .assert()
        .success();
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
}

/// A reader that goes away early (`celcap ... | head -1`) ends the program quietly: no panic.
#[test]
fn a_closed_pipe_is_not_a_panic() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_celcap"))
        .args([
            "bench-accuracy",
            "--noise",
            "0",
            "--bits",
            "all",
            "--scale",
            "given",
            "--bones",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

/// Key-frame bits in the accuracy benchmark: every N-th frame's bits given; a bad N is a clear
/// message and a non-zero exit before anything is printed.
#[test]
fn the_accuracy_benchmark_gives_key_frame_bits() {
    let run = |bits: &str| {
        bench_accuracy(&[
            "--noise",
            "1",
            "--scale",
            "given",
            "--yaw",
            "45",
            "--bits",
            bits,
            "tests/data/jumping_jacks.bvh",
        ])
    };
    let (first, key, all) = (run("first"), run("key:6"), run("all"));
    assert!(first.status.success() && key.status.success() && all.status.success());
    // Bits every quarter second land between the first frame's alone and every frame's.
    assert!(
        bench_mean(&all) < bench_mean(&key) && bench_mean(&key) < bench_mean(&first),
        "all {} key:6 {} first {}",
        bench_mean(&all),
        bench_mean(&key),
        bench_mean(&first)
    );
    for bad in ["key:0", "key:x", "keys"] {
        let out = run(bad);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        assert!(out.stdout.is_empty(), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("--bits: unknown '{bad}'")), "{err}");
    }
}

/// `--ask N` lists the proposed bits most worth checking: none when every bit is given; with
/// the first frame's bits only, N lines naming a frame, a joint and the bit proposed, and the
/// positions written as without it.
#[test]
fn ask_lists_the_proposed_bits_most_worth_checking() {
    let dir = tempfile::tempdir().unwrap();
    let run = |input: &std::path::Path, ask: bool, out: &std::path::Path| {
        let mut c = celcap();
        c.arg("solve")
            .arg(input)
            .args(["--skeleton", "tests/data/jumping_jacks.bvh", "-o"])
            .arg(out);
        if ask {
            c.args(["--ask", "3"]);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let every = run(
        std::path::Path::new("sessions/example-keypoints.json"),
        true,
        &dir.path().join("a.json"),
    );
    assert!(every.contains("0 proposed bits worth checking"), "{every}");
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string("sessions/example-keypoints.json").unwrap())
            .unwrap();
    for f in v["frames"].as_array_mut().unwrap().iter_mut().skip(1) {
        f.as_object_mut().unwrap().remove("depth");
    }
    let kp = dir.path().join("first.json");
    std::fs::write(&kp, v.to_string()).unwrap();
    let (with, without) = (dir.path().join("w.json"), dir.path().join("wo.json"));
    let err = run(&kp, true, &with);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.trim_start().starts_with("frame"))
        .collect();
    assert_eq!(lines.len(), 3, "{err}");
    for l in &lines {
        assert!(l.contains("(against"), "{l}");
        assert!(l.ends_with("near") || l.ends_with("far"), "{l}");
    }
    run(&kp, false, &without);
    assert_eq!(
        std::fs::read_to_string(&with).unwrap(),
        std::fs::read_to_string(&without).unwrap()
    );
}

/// The accuracy benchmark can take joints off its motions (`--cut Toe`: feet whose toes are BVH
/// End Sites, as some files have): the knees still fold the right way, so with exact clicks and
/// the first frame's bits the answer stays close to the one with toes (15.1 mm against 14.8;
/// before the legs were found without feet, dab had no forward without its toes: 25.6 mm);
/// cutting the root is a clear message.
#[test]
fn the_accuracy_benchmark_cuts_joints_off() {
    let run = |extra: &[&str]| {
        let args = ["--noise", "0", "--bits", "first", "--scale", "given"];
        bench_accuracy(&[&args[..], extra, &["tests/data/dab.bvh"]].concat())
    };
    let (with, without) = (bench_mean(&run(&[])), bench_mean(&run(&["--cut", "Toe"])));
    assert!(
        without < 1.2 * with + 1.0,
        "with toes {with} mm, without {without} mm"
    );
    let root = run(&["--cut", "Hips"]);
    assert!(!root.status.success());
    let err = String::from_utf8_lossy(&root.stderr);
    assert!(err.contains("dab.bvh") && err.contains("root"), "{err}");
}

/// A few clicks missing (`bench-accuracy --drop`: each click but the root's left out with a
/// chance of 3 %) leave the solve about where it was with every click: the gaps are bridged
/// for the inference, so a bone does not start again with no memory of its side after every
/// missing click (zombie, 1 px, first-frame bits: 43.7 mm against 42.9; 79.8 mm before the
/// gaps were bridged). A chance outside 0 to 1 is a clear message.
#[test]
fn the_accuracy_benchmark_leaves_clicks_out() {
    let run = |drop: &str| {
        bench_accuracy(&[
            "--noise",
            "1",
            "--bits",
            "first",
            "--scale",
            "given",
            "--drop",
            drop,
            "tests/data/zombie.bvh",
        ])
    };
    let (all, some) = (bench_mean(&run("0")), bench_mean(&run("0.03")));
    assert!(
        some < 1.2 * all + 3.0,
        "every click {all} mm, 3 % left out {some} mm"
    );
    let bad = run("1.5");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--drop"));
}

/// Drawings held for two frames (`bench-accuracy --hold 2`, animation on twos, every frame
/// clicked on its own): the default solve keeps the steps between drawings rather than
/// smoothing them as noise (zombie, 1 px, every bit: 15.2 mm against 24.1 for the per-frame
/// answer; 18.1 when a track's motion was measured over two frames only, blind to the steps). A
/// hold of 0 frames is a clear message.
#[test]
fn the_accuracy_benchmark_holds_drawings_on_twos() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "--noise",
            "1",
            "--bits",
            "all",
            "--scale",
            "given",
            "--hold",
            "2",
            "tests/data/zombie.bvh",
        ];
        args.extend_from_slice(extra);
        bench_accuracy(&args)
    };
    let (default, paper) = (
        bench_mean(&run(&[])),
        bench_mean(&run(&["--smoothing", "0"])),
    );
    assert!(
        default < 0.7 * paper,
        "on twos {default} mm, per-frame answer {paper} mm"
    );
    let bad = bench_accuracy(&["--hold", "0", "tests/data/zombie.bvh"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--hold"));
}

/// `bench-accuracy --flat-pelvis`: the motion played on its skeleton with the bones leaving the
/// root put in one plane (as the human plugin's pelvis is: no handedness). Seen from the side the
/// feet still say which way the pelvis faces, and the solve stays near the one on the skeleton
/// as captured (41 mm against 40; without the feet the flat zombie from 90 degrees read its
/// pelvis mirrored for hundreds of frames: 137 mm).
#[test]
fn a_flat_pelvis_seen_from_the_side_is_solved_about_as_well_as_the_captured_one() {
    let run = |flat: bool| {
        let mut args = vec![
            "--noise",
            "1",
            "--bits",
            "first",
            "--scale",
            "given",
            "--yaw",
            "90",
            "--seed",
            "1",
            "tests/data/zombie.bvh",
        ];
        if flat {
            args.push("--flat-pelvis");
        }
        bench_mean(&bench_accuracy(&args))
    };
    let (captured, flat) = (run(false), run(true));
    assert!(
        flat < 1.25 * captured,
        "flat {flat} mm, captured {captured} mm"
    );
}

/// A click slipped onto another line of the drawing for one frame is named on stderr and left
/// out of the solve: the joint still has its 3D position there, near the one of the clean clicks.
#[test]
fn a_slipped_click_is_named_and_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let kp = dir.path().join("kp.json");
    let synth = celcap()
        .args([
            "synth",
            "tests/data/jumping_jacks.bvh",
            "--noise",
            "1",
            "--yaw",
            "30",
        ])
        .args(["--pitch", "10", "-o"])
        .arg(&kp)
        .output()
        .unwrap();
    assert!(synth.status.success());
    let solve = |input: &std::path::Path, out: &std::path::Path| {
        let o = celcap()
            .arg("solve")
            .arg(input)
            .args(["--skeleton", "tests/data/jumping_jacks.bvh", "-o"])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let clean_out = dir.path().join("clean.json");
    let err = solve(&kp, &clean_out);
    assert!(!err.contains("slips"), "{err}");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&kp).unwrap()).unwrap();
    let knee = &mut v["frames"][40]["joints"]["LeftKnee"];
    let x = knee[0].as_f64().unwrap();
    knee[0] = Value::from(x + 30.0);
    let slipped = dir.path().join("slipped.json");
    std::fs::write(&slipped, v.to_string()).unwrap();
    let out = dir.path().join("out.json");
    let err = solve(&slipped, &out);
    assert!(
        err.contains("1 clicks far off") && err.contains("frame 40 LeftKnee"),
        "{err}"
    );
    // Frame 40's joints (skeleton units).
    let joints = |file: &std::path::Path| -> Vec<(String, [f64; 3])> {
        let v: Value = serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
        let js = v["frames"][40]["joints"].as_object().unwrap().clone();
        js.into_iter()
            .map(|(k, p)| (k, [0, 1, 2].map(|i| p[i].as_f64().unwrap())))
            .collect()
    };
    let dist = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let (clean, got) = (joints(&clean_out), joints(&out));
    let span = clean
        .iter()
        .flat_map(|a| clean.iter().map(move |b| dist(a.1, b.1)))
        .fold(0.0, f64::max);
    let knee = |js: &[(String, [f64; 3])]| js.iter().find(|j| j.0 == "LeftKnee").unwrap().1;
    // The slip is 6 % of the figure's span on screen.
    let moved = dist(knee(&clean), knee(&got));
    assert!(moved < 0.01 * span, "moved {moved} of a span of {span}");
}

/// Clicks slipped onto other lines of the drawing (`bench-accuracy --misclick`: each click moved
/// 10 to 40 px with a chance of 1 %) leave the solve near where it was with clean clicks (zombie,
/// 1 px, every bit: 12.1 mm against 10.6; 20.3 when slips were smoothed as noise). A chance
/// outside 0 to 1 is a clear message.
#[test]
fn the_accuracy_benchmark_slips_clicks() {
    let run = |chance: &str| {
        bench_accuracy(&[
            "--noise",
            "1",
            "--bits",
            "all",
            "--scale",
            "given",
            "--misclick",
            chance,
            "tests/data/zombie.bvh",
        ])
    };
    let (clean, slipped) = (bench_mean(&run("0")), bench_mean(&run("0.01")));
    assert!(
        slipped < 1.25 * clean,
        "clean clicks {clean} mm, 1 % slipped {slipped} mm"
    );
    let bad = run("2");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--misclick"));
}
