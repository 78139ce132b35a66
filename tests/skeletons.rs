//! Skeleton plugins: every bundled plugin loads; every invalid case is refused with the file, the
//! line and what is wrong; BVH files give their skeleton even with a broken motion.

use assert_cmd::Command;
use predicates::prelude::*;

fn celcap() -> Command {
    Command::cargo_bin("celcap").unwrap()
}

const BAD: &[(&str, &str, &str)] = &[
    ("cycle.yaml", "line 5", "cycle"),
    ("unknown_parent.yaml", "line 6", "unknown parent 'Spnie'"),
    ("several_roots.yaml", "line 7", "several roots"),
    ("duplicate_name.yaml", "line 7", "duplicate joint name"),
    ("nonfinite_offset.yaml", "line 5", "not a finite number"),
    (
        "segment_unknown_joint.yaml",
        "line 8",
        "unknown joint 'Tail'",
    ),
    (
        "triple_unknown_joint.yaml",
        "line 8",
        "unknown joint 'Nose'",
    ),
    (
        "contact_unknown_joint.yaml",
        "line 7",
        "unknown joint 'Foot'",
    ),
    ("unknown_field.yaml", "line 6", "unknown field `colour`"),
    (
        "wrong_format.yaml",
        "line 1",
        "expected 'celcap-skeleton/1'",
    ),
    ("truncated.yaml", "line 5", "missing field"),
    ("no_joints.yaml", "", "no joints"),
    ("short_offset.yaml", "line 5", "invalid length 2"),
];

#[test]
fn every_invalid_skeleton_is_refused_with_its_line() {
    for (file, line, what) in BAD {
        let path = format!("tests/data/bad/skeleton/{file}");
        celcap()
            .args(["skeleton", "check", &path])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(*file))
            .stderr(predicate::str::contains(*line))
            .stderr(predicate::str::contains(*what))
            .stderr(predicate::str::contains("panicked").not());
    }
}

#[test]
fn bundled_plugins_are_listed_and_shown() {
    celcap()
        .args(["skeleton", "list"])
        .assert()
        .success()
        .stdout(predicate::str::contains("human").and(predicate::str::contains("pikachu")));
    for file in [
        "skeleton_plugins/human.yaml",
        "skeleton_plugins/cartoon.yaml",
        "skeleton_plugins/pikachu.yaml",
    ] {
        celcap()
            .args(["skeleton", "check", file])
            .assert()
            .success();
    }
    celcap()
        .args(["skeleton", "show", "human"])
        .assert()
        .success()
        .stdout(predicate::str::contains("Neck, Nose, HeadTop"));
}

/// `skeleton show` says which knees and elbows the priors know of, and where from: declared by
/// a plugin, found in a BVH file's rest pose, or found in a standing pose built from the names
/// when the rest pose shows none.
#[test]
fn skeleton_show_names_the_knees_and_elbows_and_where_they_come_from() {
    let limits = |what: &str, want: &str| {
        celcap()
            .args(["skeleton", "show", what])
            .assert()
            .success()
            .stdout(predicate::str::contains(format!("joint limits: {want}")));
    };
    limits(
        "human",
        "knees LeftKnee, RightKnee; elbows LeftElbow, RightElbow; declared",
    );
    limits(
        "tests/data/dab.bvh",
        "knees RightLeg, LeftLeg; elbows RightForeArm, LeftForeArm; found in the rest pose",
    );
    // A Rokoko-style hierarchy: every bone along its joint's x axis, no knee in its rest pose.
    limits(
        "tests/data/along_x.bvh",
        "knees LeftLeg, RightLeg; elbows LeftForeArm, RightForeArm; found in a standing pose",
    );
}

#[test]
fn bvh_files_are_skeletons_even_without_a_good_motion() {
    for f in ["dab", "jumping_jacks", "zombie"] {
        celcap()
            .args(["skeleton", "check", &format!("tests/data/{f}.bvh")])
            .assert()
            .success();
    }
    let src = std::fs::read_to_string("tests/data/jumping_jacks.bvh").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("no_motion.bvh");
    std::fs::write(&cut, src.split("MOTION").next().unwrap()).unwrap();
    celcap()
        .args(["skeleton", "check", cut.to_str().unwrap()])
        .assert()
        .success()
        .stdout(predicate::str::contains("31 joints"));
    let broken = dir.path().join("broken_motion.bvh");
    std::fs::write(&broken, src.replacen("Frames: 125", "Frames: lots", 1)).unwrap();
    celcap()
        .args(["skeleton", "check", broken.to_str().unwrap()])
        .assert()
        .success();
    let twice = dir.path().join("twice.bvh");
    std::fs::write(&twice, format!("{src}\n{src}")).unwrap();
    celcap()
        .args(["skeleton", "check", twice.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("twice.bvh"));
}

#[test]
fn a_skeleton_exported_to_yaml_reads_back_the_same() {
    let out = celcap()
        .args(["skeleton", "export", "tests/data/dab.bvh"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let yaml = String::from_utf8(out.stdout).unwrap();
    let back = celcap::skeleton::yaml::parse(&yaml).unwrap();
    let orig = celcap::skeleton::load_skeleton("tests/data/dab.bvh").unwrap();
    assert_eq!(back.len(), orig.len());
    for (a, b) in back.joints.iter().zip(&orig.joints) {
        assert_eq!(a.name, b.name);
        assert!((a.offset - b.offset).length() < 1e-5);
    }
}

/// The knees and elbows of motion capture skeletons (which declare no bends) are found from
/// their rest pose: a Mixamo-style one (z up, collar bones in line with the arms, thumbs off the
/// hands) and a CMU-style one (arms hanging, zero-length hip and collar joints).
#[test]
fn the_hinges_of_motion_capture_skeletons_are_found() {
    for (file, knees, elbows) in [
        (
            "dab.bvh",
            ["LeftLeg", "RightLeg"],
            ["LeftForeArm", "RightForeArm"],
        ),
        (
            "jumping_jacks.bvh",
            ["LeftKnee", "RightKnee"],
            ["LeftElbow", "RightElbow"],
        ),
    ] {
        let src =
            std::fs::read_to_string(format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")))
                .unwrap();
        let skel = celcap::skeleton::bvh::parse(&src, file).unwrap().skeleton;
        let hinges = celcap::solve::prior::hinges(&skel);
        let mut names: Vec<&str> = hinges.iter().map(|h| skel.name(h.joint)).collect();
        names.sort();
        let mut want: Vec<&str> = knees.iter().chain(&elbows).copied().collect();
        want.sort();
        assert_eq!(names, want, "{file}");
        // Knees fold one way, elbows the other, and every hinge knows the body's forward.
        for h in &hinges {
            let front = h.front.expect("forward found");
            let knee = knees.contains(&skel.name(h.joint));
            assert!(
                h.side.dot(front) * if knee { -1.0 } else { 1.0 } > 0.99,
                "{file}"
            );
        }
    }
}
