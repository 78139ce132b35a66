//! `celcap render` end to end: a real motion made into clicks, solved, drawn from two angles.

use std::path::{Path, PathBuf};

use assert_cmd::cargo::cargo_bin_cmd;
use predicates::prelude::PredicateBooleanExt;
use predicates::str::contains;

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(p)
}

/// Keypoints of jumping_jacks.bvh seen from the front, every 12th frame.
fn keypoints(dir: &Path) -> PathBuf {
    let out = dir.join("jj.json");
    cargo_bin_cmd!("celcap")
        .arg("synth")
        .arg(data("jumping_jacks.bvh"))
        .args(["--every", "12", "-o"])
        .arg(&out)
        .assert()
        .success();
    out
}

fn render(kp: &Path, extra: &[&str], out: &Path) -> assert_cmd::assert::Assert {
    cargo_bin_cmd!("celcap")
        .arg("render")
        .arg(kp)
        .arg("--skeleton")
        .arg(data("jumping_jacks.bvh"))
        .args(extra)
        .arg("-o")
        .arg(out)
        .assert()
}

fn frames(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn one_png_per_frame_changing_over_time_and_between_angles() {
    let tmp = tempfile::tempdir().unwrap();
    let kp = keypoints(tmp.path());
    let a = tmp.path().join("side");
    let b = tmp.path().join("above");
    render(&kp, &["--yaw", "90", "--size", "160x120"], &a)
        .success()
        .stderr(contains("PNG frames"))
        // stderr is not a terminal here: no progress bar.
        .stderr(contains("rendering").not());
    render(
        &kp,
        &["--yaw", "-30", "--pitch", "40", "--size", "160x120"],
        &b,
    )
    .success();
    let (fa, fb) = (frames(&a), frames(&b));
    assert!(fa.len() >= 5, "{}", fa.len());
    assert_eq!(fa.len(), fb.len());
    assert_eq!(fa[0].file_name().unwrap(), "frame_00000.png");
    let load = |p: &Path| image::open(p).unwrap().to_rgb8();
    let first = load(&fa[0]);
    assert_eq!(first.dimensions(), (160, 120));
    // The motion shows: frames differ over time.
    let mid = load(&fa[fa.len() / 2]);
    assert_ne!(first, mid);
    // A shorter run into the same directory says the other frames are not its own.
    render(
        &kp,
        &["--yaw", "90", "--size", "160x120", "--frames", "0..2"],
        &a,
    )
    .success()
    .stderr(contains("other frame_*.png files"));
    // The angles differ.
    assert_ne!(first, load(&fb[0]));
    // Something is drawn: the ink.
    assert!(first.pixels().any(|p| p.0 == [0x2a, 0x22, 0x1c]));
}

#[test]
fn a_gif_at_the_shot_frame_rate_and_a_range_of_frames() {
    use image::AnimationDecoder;
    let tmp = tempfile::tempdir().unwrap();
    let kp = keypoints(tmp.path());
    let gif = tmp.path().join("jj.gif");
    render(
        &kp,
        &["--yaw", "45", "--size", "96x96", "--frames", "2..=5"],
        &gif,
    )
    .success()
    .stderr(contains("4-frame GIF"));
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = dec.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 4);
    // jumping_jacks.bvh is 30 fps; every 12th frame: 2.5 fps, 40 cs a frame.
    for f in &frames {
        let (n, d) = f.delay().numer_denom_ms();
        assert_eq!(n / d, 400);
    }
    assert_ne!(frames[0].buffer(), frames[2].buffer());
}

#[test]
fn side_by_side_doubles_the_width() {
    let tmp = tempfile::tempdir().unwrap();
    let kp = keypoints(tmp.path());
    let out = tmp.path().join("one.png");
    render(
        &kp,
        &[
            "--yaw",
            "90",
            "--size",
            "100x80",
            "--side-by-side",
            "--frames",
            "4",
        ],
        &out,
    )
    .success()
    .stderr(contains("no frame pictures"));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (200, 80));
}

#[test]
fn bad_requests_exit_2_and_leave_files_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let kp = keypoints(tmp.path());
    let keep = tmp.path().join("keep.png");
    std::fs::write(&keep, b"mine").unwrap();
    // Many frames into one .png.
    render(&kp, &[], &keep)
        .code(2)
        .stderr(contains("holds one frame"));
    assert_eq!(std::fs::read(&keep).unwrap(), b"mine");
    for (args, msg) in [
        (vec!["--size", "12"], "--size '12'"),
        (vec!["--frames", "9..3"], "range is empty"),
        (vec!["--frames", "5000.."], "no frame to draw"),
        (vec!["--yaw", "nan"], "--yaw"),
    ] {
        render(&kp, &args, &keep).code(2).stderr(contains(msg));
    }
    assert_eq!(std::fs::read(&keep).unwrap(), b"mine");
    render(&kp, &[], &tmp.path().join("out.mp4"))
        .code(2)
        .stderr(contains("cannot write .mp4"));
    // A regular file where the frames directory should be.
    render(&kp, &[], &tmp.path().join("jj.json"))
        .code(2)
        .stderr(contains("not a directory"));
    // A keypoints file with no skeleton.
    cargo_bin_cmd!("celcap")
        .arg("render")
        .arg(&kp)
        .arg("-o")
        .arg(tmp.path().join("x"))
        .assert()
        .code(2)
        .stderr(contains("--skeleton"));
    // A broken keypoints file names itself.
    let broken = tmp.path().join("broken.json");
    std::fs::write(
        &broken,
        "{\"format\": \"celcap-keypoints/1\", \"frames\": [",
    )
    .unwrap();
    render(&broken, &[], &tmp.path().join("y"))
        .code(2)
        .stderr(contains("broken.json"));
}

/// A picture that cannot be read at the third frame leaves the output folder as it was: the
/// frames of an earlier run are not half replaced, and no staging folder is left behind.
#[test]
fn a_bad_picture_late_in_the_shot_leaves_the_frames_folder_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let pics = dir.path().join("pics");
    std::fs::create_dir(&pics).unwrap();
    let good = data("drawings/char1/mask.png");
    std::fs::copy(&good, pics.join("p_1.png")).unwrap();
    std::fs::copy(&good, pics.join("p_2.png")).unwrap();
    std::fs::copy(data("bad/images/truncated.png"), pics.join("p_3.png")).unwrap();
    let shot = dir.path().join("shot.yaml");
    std::fs::write(
        &shot,
        "format: celcap-session/1\nskeleton: human\nsource:\n  frames: pics/p_*.png\n  fps: 24.0\nframes:\n  0:\n    key: true\n    joints:\n      Hips: 10.0 10.0\n      Spine: 10.0 8.0\n# end of celcap session\n",
    )
    .unwrap();
    let out = dir.path().join("frames");
    std::fs::create_dir(&out).unwrap();
    let earlier: Vec<(String, Vec<u8>)> = (0..3)
        .map(|k| {
            (
                format!("frame_{k:05}.png"),
                format!("earlier run {k}").into_bytes(),
            )
        })
        .collect();
    for (n, b) in &earlier {
        std::fs::write(out.join(n), b).unwrap();
    }
    cargo_bin_cmd!("celcap")
        .args(["render", "--side-by-side", "-o"])
        .arg(&out)
        .arg(&shot)
        .assert()
        .code(2)
        .stderr(contains("p_3.png"));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        earlier.iter().map(|e| e.0.clone()).collect::<Vec<_>>()
    );
    for (n, b) in &earlier {
        assert!(
            std::fs::read(out.join(n)).unwrap() == *b,
            "{n} was replaced"
        );
    }
}
