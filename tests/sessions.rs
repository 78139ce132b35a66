//! Annotation sessions end to end: crash safety (a child process killed with SIGKILL), undo,
//! refusal of damaged files, the lock, imports of real drawings, and keypoints -> session -> solve.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use celcap::session::model::{Interpolation, RootRange, RootStrategy};
use celcap::session::{
    store, BitSource, Edit, FrameSource, JointMark, Session, SessionFile, SessionStore,
};
use celcap::skeleton::load_skeleton;
use celcap::solve::Depth;
use proptest::prelude::*;

const JOINTS: [&str; 6] = ["Hips", "Spine", "Chest", "Neck", "LeftHip", "LeftKnee"];

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The i-th edit of a deterministic sequence, built on the current state.
fn edit_for(i: usize, f: &SessionFile) -> Edit {
    let frame = (i * 5) % 11;
    let joint = JOINTS[i % JOINTS.len()];
    match i % 9 {
        0..=4 => f.edit_joint(
            frame,
            joint,
            Some(JointMark {
                at: Some([i as f64 * 1.25, 1000.0 / (i as f64 + 3.0)]),
                depth: match i % 3 {
                    0 => None,
                    1 => Some((Depth::Near, BitSource::User)),
                    _ => Some((Depth::Far, BitSource::Proposed)),
                },
                occluded: i.is_multiple_of(4),
            }),
        ),
        5 => f.edit_joint(frame, joint, None),
        6 => f.edit_segment_scale("legs", Some(1.0 + i as f64 / 7.0)),
        7 => f.edit_global_scale(Some(100.0 + i as f64 / 3.0)),
        _ => f.edit_interpolation(if i.is_multiple_of(2) {
            Interpolation::Linear
        } else {
            Interpolation::Spline
        }),
    }
}

/// The states after 0, 1, 2, ... edits of the sequence, and how many of those edits were
/// journaled (no-op edits change nothing and are not journaled).
fn states(n: usize) -> (Vec<SessionFile>, Vec<usize>) {
    let mut f = SessionFile::new("human", FrameSource::default());
    let mut out = vec![f.clone()];
    let mut journaled = vec![0];
    for i in 0..n {
        let e = edit_for(i, &f);
        let real = !e.is_noop();
        e.apply(&mut f);
        out.push(f.clone());
        journaled.push(journaled[i] + usize::from(real));
    }
    (out, journaled)
}

/// Run as a child by the crash tests: opens the session, applies edits, prints `ack I` after
/// each is acknowledged, then waits to be killed. A no-op in a normal test run.
#[test]
fn child_process_helper() {
    let Ok(path) = std::env::var("CELCAP_TEST_CHILD") else {
        return;
    };
    let n: usize = std::env::var("CELCAP_TEST_EDITS").unwrap().parse().unwrap();
    let (mut s, _) = SessionStore::open(Path::new(&path)).unwrap();
    // As the terminal UI does: written before acknowledged, never fsynced here.
    let deferred = std::env::var_os("CELCAP_TEST_DEFERRED").is_some();
    s.set_deferred_sync(deferred).unwrap();
    for i in 0..n {
        let e = edit_for(i, &s.session.file);
        s.apply(e).unwrap();
        println!("ack {i}");
    }
    println!("done");
    loop {
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
}

fn spawn_child(path: &Path, edits: usize, deferred: bool) -> std::process::Child {
    let mut c = Command::new(std::env::current_exe().unwrap());
    if deferred {
        c.env("CELCAP_TEST_DEFERRED", "1");
    }
    c.args([
        "child_process_helper",
        "--exact",
        "--nocapture",
        "--test-threads=1",
    ])
    .env("CELCAP_TEST_CHILD", path)
    .env("CELCAP_TEST_EDITS", edits.to_string())
    .stdout(Stdio::piped())
    .stderr(Stdio::null())
    .spawn()
    .unwrap()
}

fn new_session(dir: &Path) -> PathBuf {
    let path = dir.join("shot.yaml");
    drop(SessionStore::create(&path, SessionFile::new("human", FrameSource::default())).unwrap());
    path
}

#[test]
fn sigkill_after_the_edits_loses_none_and_a_second_opener_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let path = new_session(d.path());
    let saved = std::fs::read(&path).unwrap();
    let n = 40;
    let mut child = spawn_child(&path, n, false);
    let out = BufReader::new(child.stdout.take().unwrap());
    for line in out.lines() {
        if line.unwrap() == "done" {
            break;
        }
    }
    // The child holds the session: a second opener is refused, and the file is untouched.
    let err = SessionStore::open(&path).unwrap_err();
    assert!(err.to_string().contains("already open"), "{err}");
    assert_eq!(err.exit_code(), 2);
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), saved, "nothing saved yet");
    let (s, report) = SessionStore::open(&path).unwrap();
    let (all, journaled) = states(n);
    assert!(journaled[n] > n / 2);
    assert_eq!(report.replayed, journaled[n]);
    assert!(
        report.warnings.iter().any(|w| w.contains("stale lock")),
        "{:?}",
        report.warnings
    );
    assert_eq!(s.session.file, all[n]);
}

#[test]
fn sigkill_in_the_middle_of_editing_keeps_every_acknowledged_edit() {
    let d = tempfile::tempdir().unwrap();
    let n = 3000;
    let (all, journaled) = states(n);
    // Deferred: as in the terminal UI, acknowledged once written, the fsync left for later (here
    // never): a killed process loses none of them either.
    for (kill_after, deferred) in [(5usize, false), (60, false), (5, true), (60, true)] {
        let sub = d.path().join(format!("r{kill_after}-{deferred}"));
        std::fs::create_dir(&sub).unwrap();
        let path = new_session(&sub);
        let mut child = spawn_child(&path, n, deferred);
        let out = BufReader::new(child.stdout.take().unwrap());
        let mut acked = None;
        for line in out.lines() {
            let line = line.unwrap();
            if let Some(i) = line.strip_prefix("ack ") {
                let i: usize = i.parse().unwrap();
                acked = Some(i);
                if i >= kill_after {
                    child.kill().unwrap();
                    break;
                }
            }
        }
        child.wait().unwrap();
        let acked = acked.unwrap() + 1;
        let (s, report) = SessionStore::open(&path).unwrap();
        let replayed = report.replayed;
        assert!(
            replayed >= journaled[acked],
            "acknowledged {acked} edits ({} journaled), replayed {replayed}",
            journaled[acked]
        );
        // The state is that after exactly the edits replayed: a prefix of the sequence.
        let k = journaled.iter().position(|&c| c == replayed).unwrap();
        assert_eq!(s.session.file, all[k], "after {replayed} journaled edits");
    }
}

fn sample_file() -> SessionFile {
    let mut f = SessionFile::new("human", FrameSource::default());
    for i in 0..12 {
        edit_for(i, &f).apply(&mut f);
    }
    f.root_depth = vec![RootRange {
        start: 0,
        end: 4,
        strategy: RootStrategy::Contact {
            joint: "LeftKnee".into(),
        },
    }];
    f
}

#[derive(Debug, Clone)]
enum Op {
    Joint(usize, usize, Option<(f64, f64, u8)>),
    Key(usize, bool),
    Seg(Option<f64>),
    Global(Option<f64>),
    Root(Vec<(usize, usize, f64)>),
    Interp(bool),
    Copy(usize, usize),
}

fn op() -> impl Strategy<Value = Op> {
    let pos = (-1e4f64..1e4, -1e4f64..1e4, 0u8..12);
    prop_oneof![
        4 => (0usize..8, 0usize..JOINTS.len(), proptest::option::of(pos)).prop_map(|(f, j, m)| Op::Joint(f, j, m)),
        1 => (0usize..8, any::<bool>()).prop_map(|(f, k)| Op::Key(f, k)),
        1 => proptest::option::of(0.1f64..10.0).prop_map(Op::Seg),
        1 => proptest::option::of(1.0f64..1e3).prop_map(Op::Global),
        1 => proptest::collection::vec((0usize..5, 0usize..5, -3.0f64..3.0), 0..3).prop_map(Op::Root),
        1 => any::<bool>().prop_map(Op::Interp),
        1 => (0usize..8, 0usize..8).prop_map(|(a, b)| Op::Copy(a, b)),
    ]
}

fn edit_of(op: &Op, f: &SessionFile) -> Edit {
    match op {
        Op::Joint(fr, j, m) => f.edit_joint(
            *fr,
            JOINTS[*j],
            m.map(|(u, v, flags)| JointMark {
                at: if flags % 5 == 4 { None } else { Some([u, v]) },
                depth: match flags % 3 {
                    0 => None,
                    1 => Some((Depth::Near, BitSource::User)),
                    _ => Some((Depth::Far, BitSource::Proposed)),
                },
                occluded: flags % 5 == 4 || flags % 2 == 1,
            }),
        ),
        Op::Key(fr, k) => f.edit_key(*fr, *k),
        Op::Seg(v) => f.edit_segment_scale("arms", *v),
        Op::Global(v) => f.edit_global_scale(*v),
        Op::Root(r) => f.edit_root_depth(
            r.iter()
                .map(|&(a, b, z)| RootRange {
                    start: a.min(b),
                    end: a.max(b),
                    strategy: RootStrategy::Manual { z },
                })
                .collect(),
        ),
        Op::Interp(l) => f.edit_interpolation(if *l {
            Interpolation::Linear
        } else {
            Interpolation::Spline
        }),
        Op::Copy(a, b) => f.edit_copy_frame(*a, *b),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn any_edits_then_as_many_undos_give_back_the_original(ops in proptest::collection::vec(op(), 0..40)) {
        let original = sample_file();
        let mut s = Session::new(original.clone(), load_skeleton("human").unwrap(), 8);
        let mut applied = 0;
        for o in &ops {
            let e = edit_of(o, &s.file);
            if s.apply(e) {
                applied += 1;
            }
        }
        let after = s.file.clone();
        for _ in 0..applied {
            prop_assert!(s.undo().is_some());
        }
        prop_assert!(s.undo().is_none());
        prop_assert_eq!(&s.file, &original);
        // And redo gives the edited state back.
        for _ in 0..applied {
            prop_assert!(s.redo().is_some());
        }
        prop_assert_eq!(&s.file, &after);
        // The text round-trips too.
        let text = celcap::session::file::to_yaml(&after);
        prop_assert_eq!(celcap::session::file::parse(&text).unwrap(), after);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Journaled edits, undos and redos replay to the same state after an unsaved run.
    #[test]
    fn journal_replay_reproduces_any_run(ops in proptest::collection::vec((op(), 0u8..4), 1..25)) {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("s.yaml");
        let mut s = SessionStore::create(&path, sample_file()).unwrap();
        for (i, (o, what)) in ops.iter().enumerate() {
            match what {
                0 => { s.undo().unwrap(); }
                1 => { s.redo().unwrap(); }
                _ => { let e = edit_of(o, &s.session.file); s.apply(e).unwrap(); }
            }
            if i == ops.len() / 2 {
                s.save().unwrap();
            }
        }
        let expect = s.session.file.clone();
        // A crash: no save, no cleanup (the lock is released as by the OS).
        std::mem::forget(s);
        std::fs::remove_file(store::lock_path(&path)).unwrap();
        let (s, _) = SessionStore::open(&path).unwrap();
        prop_assert_eq!(&s.session.file, &expect);
    }
}

/// A saved session's text with several frames and every kind of mark.
fn sample_text(dir: &Path) -> (PathBuf, Vec<u8>) {
    let path = dir.join("shot.yaml");
    let mut s = SessionStore::create(&path, sample_file()).unwrap();
    s.save().unwrap();
    drop(s);
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

fn assert_refused_untouched(path: &Path, bytes: &[u8], what: &str) {
    std::fs::write(path, bytes).unwrap();
    let err = match SessionStore::open(path) {
        Ok(_) => panic!("{what}: a damaged session was opened"),
        Err(e) => e,
    };
    let celcap::Error::Input(ie) = &err else {
        panic!("{what}: not an input error: {err}");
    };
    assert!(ie.location.line.is_some(), "{what}: no line: {err}");
    assert!(ie.location.column.is_some(), "{what}: no column: {err}");
    assert_eq!(
        ie.location.file.as_deref(),
        Some(path.display().to_string().as_str()),
        "{what}: {err}"
    );
    assert_eq!(err.exit_code(), 2);
    assert_eq!(std::fs::read(path).unwrap(), bytes, "{what}: file changed");
    assert!(!store::lock_path(path).exists(), "{what}: lock left behind");
    // Solving refuses it the same way.
    assert!(celcap::shot::load_shot(path, None).is_err());
}

#[test]
fn a_broken_line_is_refused_with_its_line_and_column_and_left_untouched() {
    let d = tempfile::tempdir().unwrap();
    let (path, good) = sample_text(d.path());
    let text = String::from_utf8(good.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mark_line = lines
        .iter()
        .position(|l| l.trim_start().starts_with("Hips:"))
        .unwrap();
    let cases: Vec<(String, String, usize)> = vec![
        (
            "a joint with a stray word".into(),
            text.replacen(
                lines[mark_line],
                &format!("{} sideways", lines[mark_line]),
                1,
            ),
            mark_line + 1,
        ),
        (
            "an unclosed bracket".into(),
            text.replacen(lines[mark_line], "      Hips: [12.0, 3", 1),
            mark_line + 1,
        ),
        (
            "a bad fps".into(),
            text.replacen("fps: 24.0", "fps: -3", 1),
            lines.iter().position(|l| l.contains("fps:")).unwrap() + 1,
        ),
        (
            "a tab in the indentation".into(),
            text.replacen(
                lines[mark_line],
                &format!("\t{}", lines[mark_line].trim()),
                1,
            ),
            mark_line + 1,
        ),
        (
            "an unknown field".into(),
            text.replacen("interpolation:", "interpolashun:", 1),
            lines
                .iter()
                .position(|l| l.starts_with("interpolation:"))
                .unwrap()
                + 1,
        ),
    ];
    for (what, bad, line) in cases {
        assert_refused_untouched(&path, bad.as_bytes(), &what);
        let err = SessionStore::open(&path).unwrap_err();
        let celcap::Error::Input(ie) = &err else {
            unreachable!()
        };
        assert_eq!(ie.location.line, Some(line), "{what}: {err}");
    }
    // A newer version is refused, not mangled.
    let newer = text.replacen("celcap-session/1", "celcap-session/2", 1);
    assert_refused_untouched(&path, newer.as_bytes(), "newer version");
    let err = SessionStore::open(&path).unwrap_err();
    assert!(err.to_string().contains("newer"), "{err}");
}

#[test]
fn a_truncated_file_is_refused_at_every_length_and_left_untouched() {
    let d = tempfile::tempdir().unwrap();
    let (path, good) = sample_text(d.path());
    // Every cut except the whole file and a cut that only drops the final newline.
    for len in 0..good.len() - 1 {
        assert_refused_untouched(&path, &good[..len], &format!("cut at byte {len}"));
    }
    std::fs::write(&path, &good).unwrap();
    assert!(SessionStore::open(&path).is_ok());
}

fn run(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_celcap"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_four_drawings_import_and_solve() {
    let d = tempfile::tempdir().unwrap();
    for c in 1..=4 {
        let cfg = data(&format!("tests/data/drawings/char{c}/char_cfg.yaml"));
        let cfg_s = cfg.to_str().unwrap();
        // Onto the human skeleton with the built-in map.
        let human = format!("human{c}.yaml");
        ok(&run(
            &["import", cfg_s, "--skeleton", "human", "-o", &human],
            d.path(),
        ));
        let shot = celcap::shot::load_shot(&d.path().join(&human), None).unwrap();
        assert_eq!(shot.frames.len(), 1);
        let given = shot.frames[0].points.iter().filter(|p| p.is_some()).count();
        assert_eq!(given, 16, "char{c}");
        assert!(shot.images[0].as_ref().unwrap().ends_with("texture.png"));
        let solved = shot.solve().unwrap();
        let n_solved = solved.solution.poses[0].joints.iter().flatten().count();
        assert_eq!(n_solved, 16, "char{c}");
        // Onto its own skeleton: the drawing is the rest pose, so it solves flat and exact.
        let plugin = format!("char{c}.yaml");
        ok(&run(
            &["skeleton", "from-drawing", cfg_s, "-o", &plugin],
            d.path(),
        ));
        ok(&run(&["skeleton", "check", &plugin], d.path()));
        let own = format!("own{c}.yaml");
        ok(&run(
            &["import", cfg_s, "--skeleton", &plugin, "-o", &own],
            d.path(),
        ));
        let shot = celcap::shot::load_shot(&d.path().join(&own), None).unwrap();
        let solved = shot.solve().unwrap();
        assert!((solved.scales.pixels_per_unit - 1.0).abs() < 1e-9);
        let pose = &solved.solution.poses[0];
        let cfg =
            celcap::formats::char_cfg::parse(&std::fs::read_to_string(&cfg).unwrap()).unwrap();
        let root = cfg
            .skeleton
            .iter()
            .find(|j| j.parent.is_none())
            .unwrap()
            .loc;
        for j in &cfg.skeleton {
            let k = shot.skeleton.index_of(&j.name).unwrap();
            let p = pose.joints[k].unwrap();
            let r = pose.joints[0].unwrap();
            assert!((p.x - r.x - (j.loc[0] - root[0])).abs() < 1e-9);
            assert!((p.y - r.y + (j.loc[1] - root[1])).abs() < 1e-9);
            assert!((p.z - r.z).abs() < 1e-6, "char{c} {}: z {}", j.name, p.z);
        }
        // Importing over an existing session is refused and leaves it alone.
        let before = std::fs::read(d.path().join(&own)).unwrap();
        let o = run(
            &["import", cfg_s, "--skeleton", &plugin, "-o", &own],
            d.path(),
        );
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(std::fs::read(d.path().join(&own)).unwrap(), before);
    }
}

#[test]
fn keypoints_imported_into_a_session_solve_to_the_same_3d() {
    let d = tempfile::tempdir().unwrap();
    let kp = data("sessions/example-keypoints.json");
    let bvh = data("tests/data/jumping_jacks.bvh");
    let (kp_s, bvh_s) = (kp.to_str().unwrap(), bvh.to_str().unwrap());
    ok(&run(
        &["import", kp_s, "--skeleton", bvh_s, "-o", "s.yaml"],
        d.path(),
    ));
    let direct = celcap::shot::load_shot(&kp, Some(bvh_s)).unwrap();
    let via = celcap::shot::load_shot(&d.path().join("s.yaml"), None).unwrap();
    assert_eq!(direct.frames, via.frames);
    let (a, b) = (direct.solve().unwrap(), via.solve().unwrap());
    assert_eq!(a.solution.poses.len(), b.solution.poses.len());
    let mut worst: f64 = 0.0;
    for (pa, pb) in a.solution.poses.iter().zip(&b.solution.poses) {
        for (x, y) in pa.joints.iter().zip(&pb.joints) {
            match (x, y) {
                (Some(x), Some(y)) => worst = worst.max((*x - *y).length()),
                (None, None) => {}
                _ => panic!("a joint solved one way and not the other"),
            }
        }
    }
    assert!(worst < 1e-9, "worst difference {worst}");
    // The command line gives the same positions file, and a session needs no --skeleton.
    let out_kp = ok(&run(&["solve", kp_s, "--skeleton", bvh_s], d.path()));
    let o = run(&["solve", "s.yaml"], d.path());
    let out_s = ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("frame     0: key"), "{stderr}");
    assert!(stderr.contains("residual"), "{stderr}");
    let (ja, jb): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&out_kp).unwrap(),
        serde_json::from_str(&out_s).unwrap(),
    );
    let (fa, fb) = (
        ja["frames"].as_array().unwrap(),
        jb["frames"].as_array().unwrap(),
    );
    assert_eq!(fa.len(), fb.len());
    let mut worst: f64 = 0.0;
    for (a, b) in fa.iter().zip(fb) {
        assert_eq!(a["index"], b["index"]);
        let (ja, jb) = (
            a["joints"].as_object().unwrap(),
            b["joints"].as_object().unwrap(),
        );
        assert_eq!(ja.len(), jb.len());
        for (name, p) in ja {
            for k in 0..3 {
                let (x, y) = (p[k].as_f64().unwrap(), jb[name][k].as_f64().unwrap());
                worst = worst.max((x - y).abs());
            }
        }
    }
    assert!(worst < 1e-9, "positions files differ by {worst}");
}

#[test]
fn celcap_new_makes_a_session_over_pictures_with_holds() {
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("art/frames");
    std::fs::create_dir_all(&frames).unwrap();
    for i in [1, 2, 10] {
        std::fs::copy(
            data("tests/data/drawings/char1/texture.png"),
            frames.join(format!("f{i}.png")),
        )
        .unwrap();
    }
    std::fs::create_dir(d.path().join("shots")).unwrap();
    ok(&run(
        &[
            "new",
            "shots/a.yaml",
            "--skeleton",
            "human",
            "--frames",
            "art/frames/f*.png",
            "--fps",
            "12",
            "--hold",
            "2",
        ],
        d.path(),
    ));
    let (s, report) = SessionStore::open(&d.path().join("shots/a.yaml")).unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(
        s.session.file.source.frames.as_deref(),
        Some("../art/frames/f*.png")
    );
    assert_eq!(s.session.frame_count, 6);
    let name = |f| {
        s.frame_image(f)
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
    };
    assert_eq!(name(0).as_deref(), Some("f1.png"));
    assert_eq!(name(3).as_deref(), Some("f2.png"));
    assert_eq!(name(5).as_deref(), Some("f10.png"));
    assert_eq!(name(6), None);
    drop(s);
    // Refuses to overwrite; refuses a folder without pictures.
    let o = run(
        &[
            "new",
            "shots/a.yaml",
            "--skeleton",
            "human",
            "--frames",
            "art/frames",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let o = run(
        &[
            "new",
            "shots/b.yaml",
            "--skeleton",
            "human",
            "--frames",
            "shots",
        ],
        d.path(),
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!d.path().join("shots/b.yaml").exists());
}

#[test]
fn the_example_sessions_load_and_solve() {
    let mut n = 0;
    for entry in std::fs::read_dir(data("sessions")).unwrap() {
        let p = entry.unwrap().path();
        if !celcap::session::looks_like_session(&p) {
            continue;
        }
        n += 1;
        let text = std::fs::read_to_string(&p).unwrap();
        let file =
            celcap::session::file::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        // Saved by this version: writing it again gives the same bytes.
        assert_eq!(
            celcap::session::file::to_yaml(&file),
            text,
            "{}",
            p.display()
        );
        let shot = celcap::shot::load_shot(&p, None).unwrap();
        assert!(
            shot.session.as_ref().unwrap().warnings.is_empty(),
            "{}",
            p.display()
        );
        shot.solve().unwrap();
    }
    assert!(n >= 3);
}

#[test]
fn the_documented_example_parses() {
    let doc = std::fs::read_to_string(data("docs/session-format.md")).unwrap();
    let start = doc.find("```yaml\n").unwrap() + 8;
    let end = start + doc[start..].find("```").unwrap();
    let f = celcap::session::file::parse(&doc[start..end]).unwrap();
    assert_eq!(f.source.hold, 2);
    assert_eq!(
        f.mark(0, "RightKnee").unwrap().depth,
        Some((Depth::Far, BitSource::Proposed))
    );
    assert!(f.mark(0, "RightWrist").unwrap().at.is_none());
}

#[test]
fn solve_writes_proposed_bits_back_into_a_session() {
    let d = tempfile::tempdir().unwrap();
    let kp = data("sessions/example-keypoints.json");
    let bvh = data("tests/data/jumping_jacks.bvh");
    ok(&run(
        &[
            "import",
            kp.to_str().unwrap(),
            "--skeleton",
            bvh.to_str().unwrap(),
            "-o",
            "s.yaml",
        ],
        d.path(),
    ));
    let path = d.path().join("s.yaml");
    // Drop the user's bits of one frame, so the solve proposes them.
    let (mut s, _) = SessionStore::open(&path).unwrap();
    let marks: Vec<(String, JointMark)> = s.session.file.frames[&3]
        .joints
        .iter()
        .map(|(n, m)| (n.clone(), *m))
        .collect();
    for (name, m) in &marks {
        let e = s
            .session
            .file
            .edit_joint(3, name, Some(JointMark { depth: None, ..*m }));
        s.apply(e).unwrap();
    }
    s.save().unwrap();
    drop(s);
    ok(&run(
        &["solve", "s.yaml", "--write-proposed", "-o", "-"],
        d.path(),
    ));
    let f = celcap::session::file::read(&path).unwrap();
    let proposed = f.frames[&3]
        .joints
        .values()
        .filter(|m| matches!(m.depth, Some((_, BitSource::Proposed))))
        .count();
    assert!(proposed > 20, "{proposed}");
    // Other frames keep the user's bits.
    assert!(f.frames[&4]
        .joints
        .values()
        .all(|m| !matches!(m.depth, Some((_, BitSource::Proposed)))));
    assert!(!store::lock_path(&path).exists());
    // A keypoints file is refused.
    let o = run(
        &[
            "solve",
            kp.to_str().unwrap(),
            "--skeleton",
            bvh.to_str().unwrap(),
            "--write-proposed",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn coco_and_openpose_import_onto_human_and_solve() {
    let d = tempfile::tempdir().unwrap();
    // A standing figure, COCO-17 order, pixels.
    let pts: [(f64, f64); 17] = [
        (300.0, 100.0),
        (310.0, 90.0),
        (290.0, 90.0),
        (320.0, 95.0),
        (280.0, 95.0),
        (340.0, 150.0),
        (260.0, 150.0),
        (350.0, 220.0),
        (250.0, 220.0),
        (355.0, 290.0),
        (245.0, 290.0),
        (325.0, 300.0),
        (275.0, 300.0),
        (330.0, 400.0),
        (270.0, 400.0),
        (330.0, 500.0),
        (270.0, 500.0),
    ];
    let mut kp = Vec::new();
    for (u, v) in pts {
        kp.extend([u, v, 2.0]);
    }
    let coco = serde_json::json!({
        "images": [{"id": 1, "file_name": "a.png"}, {"id": 2, "file_name": "b.png"}],
        "annotations": [{"image_id": 1, "keypoints": kp}, {"image_id": 2, "keypoints": kp}],
        "categories": [{"id": 1, "name": "person", "keypoints": celcap::formats::coco::COCO17}]
    });
    std::fs::write(d.path().join("coco.json"), coco.to_string()).unwrap();
    ok(&run(
        &["import", "coco.json", "--skeleton", "human", "-o", "c.yaml"],
        d.path(),
    ));
    let shot = celcap::shot::load_shot(&d.path().join("c.yaml"), None).unwrap();
    assert_eq!(shot.frames.len(), 2);
    let hips = shot.skeleton.index_of("Hips").unwrap();
    assert_eq!(
        shot.frames[0].points[hips],
        Some(glam::DVec2::new(300.0, 300.0))
    );
    let solved = shot.solve().unwrap();
    assert!(solved.solution.poses[0].joints.iter().flatten().count() >= 15);
    // A map given by hand wins over the built-in one.
    ok(&run(
        &[
            "import",
            "coco.json",
            "--skeleton",
            "human",
            "-o",
            "m.yaml",
            "--map",
            "Hips=left_hip",
            "--map",
            "Spine=nose",
        ],
        d.path(),
    ));
    let f = celcap::session::file::read(&d.path().join("m.yaml")).unwrap();
    assert_eq!(f.mark(0, "Hips").unwrap().at, Some([325.0, 300.0]));
    assert!(
        f.mark(0, "LeftKnee").is_none(),
        "only the map and same names are used"
    );
    // OpenPose BODY_25, a folder of frames.
    let op = d.path().join("op");
    std::fs::create_dir(&op).unwrap();
    let body25: Vec<f64> = (0..25)
        .flat_map(|i| [300.0 + i as f64, 100.0 + 15.0 * i as f64, 0.9])
        .collect();
    for i in [1, 2, 10] {
        let j = serde_json::json!({"version": 1.3, "people": [{"pose_keypoints_2d": body25}]});
        std::fs::write(
            op.join(format!("clip_{i:012}_keypoints.json")),
            j.to_string(),
        )
        .unwrap();
    }
    ok(&run(
        &["import", "op", "--skeleton", "human", "-o", "o.yaml"],
        d.path(),
    ));
    let f = celcap::session::file::read(&d.path().join("o.yaml")).unwrap();
    assert_eq!(f.key_frames(), [0, 1, 2]);
    assert_eq!(
        f.mark(0, "Hips").unwrap().at,
        Some([308.0, 220.0]),
        "MidHip"
    );
    // Malformed input: exit 2 naming the file, nothing written.
    std::fs::write(
        d.path().join("bad.json"),
        "{\"annotations\": [{\"image_id\": 1, \"keypoints\": [1, 2]}]}",
    )
    .unwrap();
    let o = run(
        &["import", "bad.json", "--skeleton", "human", "-o", "b.yaml"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.json"));
    assert!(!d.path().join("b.yaml").exists());
}
