//! The terminal UI without a terminal: key sequences against the application state, and
//! TestBackend snapshots of the main screens.

use std::path::PathBuf;

use celcap::session::{BitSource, FrameSource, JointMark, RootStrategy, Session, SessionFile};
use celcap::skeleton::load_skeleton;
use celcap::solve::Depth;
use celcap::tui::app::{Action, App, Panel};
use celcap::tui::images::{Encoder, Images};
use celcap::tui::keymap::{Key, Keymap};
use celcap::tui::store::MemoryStore;
use celcap::tui::view::{self, Painter};
use ratatui::backend::TestBackend;
use ratatui::Terminal;

fn picture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/drawings/char1/texture.png")
}

/// A human session of `frames` frames with the rest pose placed on frame 0 (scaled to a picture
/// of 508x602), nothing elsewhere.
fn session(frames: usize, placed: bool) -> Session {
    posed_session(frames, |f| placed && f == 0, 0.0)
}

/// A human session of `frames` frames with the rest pose turned `yaw` degrees about the vertical
/// placed (as [`session`]'s) on the key frames `key(f)`, nothing elsewhere.
fn posed_session(frames: usize, key: impl Fn(usize) -> bool, yaw: f64) -> Session {
    let sk = load_skeleton("human").unwrap();
    let mut file = SessionFile::new(
        "human",
        FrameSource {
            frame_count: Some(frames),
            ..FrameSource::default()
        },
    );
    let rest = sk.rest_positions();
    let (c, s) = (yaw.to_radians().cos(), yaw.to_radians().sin());
    for f in (0..frames).filter(|&f| key(f)) {
        let fa = file.frames.entry(f).or_default();
        fa.key = true;
        for (j, p) in rest.iter().enumerate() {
            let x = c * p.x + s * p.z;
            fa.joints.insert(
                sk.name(j).to_string(),
                JointMark::at(254.0 + x * 250.0, 330.0 - p.y * 250.0),
            );
        }
    }
    Session::new(file, sk, frames)
}

fn app_with(s: Session, pictures: bool) -> App {
    let images = if pictures { vec![picture()] } else { vec![] };
    let mut a = App::new(Box::new(MemoryStore::new(s, images)), Keymap::defaults());
    a.update(Action::Resize {
        width: 160,
        height: 48,
    });
    a
}

fn keys(app: &mut App, names: &[&str]) {
    for n in names {
        app.update(Action::Key(Key::parse(n).unwrap()));
    }
}

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3
}

fn mark(app: &App, joint: &str) -> Option<JointMark> {
    app.session().file.mark(app.frame, joint).copied()
}

#[test]
fn enter_places_joints_in_click_order_and_advances() {
    let mut a = app_with(session(3, false), true);
    assert_eq!(a.joint_name(), "Hips");
    keys(&mut a, &["enter"]);
    let hips = mark(&a, "Hips").unwrap().at.unwrap();
    // The cursor starts at the picture's centre (508x602).
    assert_eq!(hips, [254.0, 301.0]);
    assert_eq!(a.joint_name(), "Spine");
    // The cursor moves with the arrows for a joint not placed yet; enter places it there.
    keys(&mut a, &["up", "up", "shift-up", "enter"]);
    assert_eq!(mark(&a, "Spine").unwrap().at.unwrap(), [254.0, 289.0]);
    assert_eq!(a.joint_name(), "Chest");
    assert!(a.session().file.is_key(0));
}

#[test]
fn arrows_nudge_a_placed_joint_by_one_or_ten_pixels_and_finer_when_zoomed() {
    let mut a = app_with(session(3, true), true);
    keys(&mut a, &["tab"]); // all placed: the selection wraps from Hips to Spine.
    let name = a.joint_name();
    let p0 = mark(&a, &name).unwrap().at.unwrap();
    keys(&mut a, &["right"]);
    assert_eq!(mark(&a, &name).unwrap().at.unwrap(), [p0[0] + 1.0, p0[1]]);
    keys(&mut a, &["shift-down"]);
    assert_eq!(
        mark(&a, &name).unwrap().at.unwrap(),
        [p0[0] + 1.0, p0[1] + 10.0]
    );
    keys(&mut a, &["z", "left"]);
    assert_eq!(
        mark(&a, &name).unwrap().at.unwrap(),
        [p0[0] + 0.5, p0[1] + 10.0]
    );
    // Undo walks the edits back.
    keys(&mut a, &["u", "u", "u"]);
    assert_eq!(mark(&a, &name).unwrap().at.unwrap(), p0);
    keys(&mut a, &["ctrl-r"]);
    assert_eq!(mark(&a, &name).unwrap().at.unwrap(), [p0[0] + 1.0, p0[1]]);
}

#[test]
fn flip_turns_a_proposed_bit_into_the_users_opposite_one() {
    let mut a = app_with(session(3, true), true);
    keys(&mut a, &["tab"]);
    let j = a.joint;
    let name = a.joint_name();
    let (proposed, src) = a.bit_of(j).unwrap();
    assert_eq!(src, BitSource::Proposed);
    keys(&mut a, &["f"]);
    assert_eq!(
        mark(&a, &name).unwrap().depth,
        Some((proposed.flipped(), BitSource::User))
    );
    keys(&mut a, &["f"]);
    assert_eq!(
        mark(&a, &name).unwrap().depth,
        Some((proposed, BitSource::User))
    );
    // The root has no bit.
    keys(&mut a, &["backtab", "f"]);
    assert_eq!(a.joint_name(), "Hips");
    assert_eq!(mark(&a, "Hips").unwrap().depth, None);
    assert!(a.status.contains("root"), "{}", a.status);
}

/// A human turned 30 degrees from the camera, still, on the key frames `key(f)` of a shot: its
/// limbs leave the picture plane, and with no bit given every one of them is a guess.
fn turned_session(frames: usize, key: impl Fn(usize) -> bool) -> Session {
    posed_session(frames, key, 30.0)
}

#[test]
fn b_asks_for_the_least_sure_bit_and_y_keeps_it() {
    let mut a = app_with(turned_session(6, |_| true), false);
    keys(&mut a, &["b"]);
    let (f, j, name) = (a.frame, a.joint, a.joint_name());
    assert!(a.status.contains("nearer or farther"), "{}", a.status);
    let (proposed, src) = a.bit_of(j).unwrap();
    assert_eq!(src, BitSource::Proposed);
    // y keeps the proposed bit as the user's; the next question is about another bit.
    keys(&mut a, &["y"]);
    assert_eq!(
        mark(&a, &name).unwrap().depth,
        Some((proposed, BitSource::User))
    );
    keys(&mut a, &["y"]);
    assert!(a.status.contains("already yours"), "{}", a.status);
    keys(&mut a, &["b"]);
    assert_ne!((a.frame, a.joint), (f, j));
    // With in-betweens, only a frame where the joint is placed is asked about (a bit is given on
    // a mark).
    let mut keyed = app_with(turned_session(9, |f| f.is_multiple_of(4)), false);
    for _ in 0..3 {
        keys(&mut keyed, &["b"]);
        assert!(
            keyed.frame.is_multiple_of(4),
            "frame {}: {}",
            keyed.frame,
            keyed.status
        );
        keys(&mut keyed, &["y"]);
        assert!(
            keyed.status.contains(" near") || keyed.status.contains(" far"),
            "{}",
            keyed.status
        );
    }
    // Nothing to ask about before anything is placed.
    let mut empty = app_with(session(3, false), false);
    keys(&mut empty, &["b"]);
    assert!(empty.status.contains("no proposed bit"), "{}", empty.status);
}

#[test]
fn occluded_delete_key_and_copy() {
    let mut a = app_with(session(3, true), true);
    keys(&mut a, &["o"]);
    assert!(mark(&a, "Hips").unwrap().occluded);
    keys(&mut a, &["o", "x"]);
    assert_eq!(mark(&a, "Hips"), None);
    keys(&mut a, &["u"]);
    assert!(mark(&a, "Hips").is_some());
    // Copy frame 0 onto frame 1.
    keys(&mut a, &[".", "c"]);
    assert_eq!(a.frame, 1);
    assert_eq!(
        a.session().file.frames[&1].joints,
        a.session().file.frames[&0].joints
    );
    assert!(a.session().file.is_key(1));
    keys(&mut a, &["k"]);
    assert!(!a.session().file.is_key(1));
    // Key frame jumps.
    keys(&mut a, &["end", "<"]);
    assert_eq!(a.frame, 0);
}

#[test]
fn a_click_places_and_a_drag_moves_as_one_edit() {
    let mut a = app_with(session(3, false), true);
    let vp = a.viewport();
    let (c, r) = (vp.cells.x + 10, vp.cells.y + 5);
    let want = vp.to_px(c, r).unwrap();
    a.update(Action::Click { col: c, row: r });
    assert!(close(mark(&a, "Hips").unwrap().at.unwrap(), want));
    assert_eq!(a.joint_name(), "Spine");
    // Pick up Hips and drag it.
    a.update(Action::Click { col: c, row: r });
    assert_eq!(a.joint_name(), "Hips");
    a.update(Action::Drag {
        col: c + 3,
        row: r + 1,
    });
    a.update(Action::Drag {
        col: c + 6,
        row: r + 2,
    });
    // Not applied until released.
    assert!(close(mark(&a, "Hips").unwrap().at.unwrap(), want));
    a.update(Action::Release {
        col: c + 6,
        row: r + 2,
    });
    let moved = vp.to_px(c + 6, r + 2).unwrap();
    assert!(close(mark(&a, "Hips").unwrap().at.unwrap(), moved));
    keys(&mut a, &["u"]);
    assert!(close(mark(&a, "Hips").unwrap().at.unwrap(), want));
    // A click on the timeline goes to that frame.
    let g = a.geometry();
    a.update(Action::Click {
        col: g.timeline.x + g.timeline.width - 1,
        row: g.timeline.y,
    });
    assert_eq!(a.frame, 2);
}

#[test]
fn segment_scales_step_and_reset() {
    let mut a = app_with(session(3, true), true);
    keys(&mut a, &["S", "]"]);
    assert_eq!(a.panel, Panel::Scales);
    let seg = a.session().skeleton.segments[0].name.clone();
    let (est, user, _) = a.scale_values(1);
    assert_eq!(user, None);
    keys(&mut a, &["+"]);
    let (_, user, _) = a.scale_values(1);
    assert!((user.unwrap() - (est.unwrap() + 0.01)).abs() < 1e-9);
    keys(&mut a, &["}"]);
    let (_, user, _) = a.scale_values(1);
    assert!((user.unwrap() - (est.unwrap() + 0.11)).abs() < 1e-9);
    keys(&mut a, &["e"]);
    assert_eq!(a.scale_values(1).1, None);
    assert!(a
        .session()
        .file
        .scale
        .segments
        .get(&seg)
        .is_none_or(|s| s.user.is_none()));
}

#[test]
fn root_depth_for_a_marked_range_cycles_strategies() {
    let mut a = app_with(session(10, true), true);
    keys(&mut a, &[".", ".", "m", ".", ".", ".", "r"]);
    let r = &a.session().file.root_depth;
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].start, r[0].end), (2, 5));
    assert!(matches!(r[0].strategy, RootStrategy::Manual { .. }));
    keys(&mut a, &["+"]);
    match a.session().file.root_depth[0].strategy {
        RootStrategy::Manual { z } => assert!(z > 0.0),
        ref o => panic!("{o:?}"),
    }
    keys(&mut a, &["r"]);
    assert!(matches!(
        a.session().file.root_depth[0].strategy,
        RootStrategy::Contact { .. }
    ));
    keys(&mut a, &["r"]);
    assert_eq!(
        a.session().file.root_depth[0].strategy,
        RootStrategy::Velocity
    );
    keys(&mut a, &["r"]);
    assert!(matches!(
        a.session().file.root_depth[0].strategy,
        RootStrategy::Scale { .. }
    ));
    keys(&mut a, &["e"]);
    assert!(a.session().file.root_depth.is_empty());
}

#[test]
fn help_takes_keys_while_open_and_q_quits() {
    let mut a = app_with(session(3, true), true);
    keys(&mut a, &["?"]);
    assert!(a.help.is_some());
    keys(&mut a, &["down", "down"]);
    assert_eq!(a.help, Some(2));
    // Any other key closes the help and does nothing else.
    keys(&mut a, &["q"]);
    assert!(a.help.is_none());
    assert!(!a.quit);
    keys(&mut a, &["q"]);
    assert!(a.quit);
}

#[test]
fn playback_ticks_through_frames_and_wraps() {
    let mut a = app_with(session(3, true), true);
    a.update(Action::Tick);
    assert_eq!(a.frame, 0);
    keys(&mut a, &["space"]);
    for _ in 0..4 {
        a.update(Action::Tick);
    }
    assert_eq!(a.frame, 1);
}

#[test]
fn problems_are_found_and_jumped_to() {
    let mut s = session(6, true);
    // Frame 4: a key frame with one joint only.
    let e = s
        .file
        .edit_joint(4, "Hips", Some(JointMark::at(250.0, 300.0)));
    s.apply(e);
    let mut a = app_with(s, true);
    assert!(a.problems[4]);
    keys(&mut a, &["n"]);
    assert_eq!(a.frame, 4);
    assert!(a.status.contains("not placed"), "{}", a.status);
}

#[test]
fn user_keys_apply() {
    let km = Keymap::with_overrides("flip_bit: [b]\n", "keys.yaml").unwrap();
    let mut a = App::new(Box::new(MemoryStore::new(session(3, true), vec![])), km);
    keys(&mut a, &["tab", "b"]);
    let name = a.joint_name();
    assert!(matches!(
        mark(&a, &name).unwrap().depth,
        Some((_, BitSource::User))
    ));
    let before = a.session().file.clone();
    keys(&mut a, &["f"]);
    assert_eq!(a.session().file, before);
}

/// A click slipped onto another line for one frame (the clicks of every frame a little noisy,
/// the figure turning) is a problem of its frame (`n` finds it), named in words and marked in the
/// list of joints; the solve leaves it out.
#[test]
fn a_slipped_click_is_a_problem_named_and_marked() {
    let mut s = posed_session(30, |_| false, 0.0);
    let rest = s.skeleton.rest_positions();
    let names: Vec<String> = s.skeleton.joints.iter().map(|j| j.name.clone()).collect();
    let knee = s.skeleton.index_of("LeftKnee").unwrap();
    for f in 0..30 {
        let yaw = (f as f64 * 2.0).to_radians();
        for (j, p) in rest.iter().enumerate() {
            // About 0.9 px of noise, deterministic.
            let h = |k: usize| ((f * 7919 + j * 104_729 + k * 31) % 97) as f64 / 97.0 - 0.5;
            let x = yaw.cos() * p.x + yaw.sin() * p.z;
            let slip = if (f, j) == (15, knee) { 25.0 } else { 0.0 };
            let m = JointMark::at(
                254.0 + x * 250.0 + 3.0 * h(0) + slip,
                330.0 - p.y * 250.0 + 3.0 * h(1),
            );
            let e = s.file.edit_joint(f, &names[j], Some(m));
            s.apply(e);
        }
    }
    let mut a = app_with(s, false);
    assert_eq!(a.solved.as_ref().unwrap().slips, vec![(15, knee)]);
    keys(&mut a, &["."; 15]);
    assert_eq!(a.frame, 15);
    assert!(a.problems[15]);
    let text = a.problem_text();
    assert!(text.contains("LeftKnee placed far off its track"), "{text}");
    assert_eq!(a.frame_slips(), vec![knee]);
    let t = render(&mut a, 160, 48);
    let text: String = t
        .backend()
        .buffer()
        .content()
        .iter()
        .map(|c| c.symbol())
        .collect();
    assert_eq!(text.matches("slip?").count(), 1);
    keys(&mut a, &["."]);
    assert!(a.frame_slips().is_empty());
}

fn render(app: &mut App, w: u16, h: u16) -> Terminal<TestBackend> {
    app.update(Action::Resize {
        width: w,
        height: h,
    });
    app.load_dims();
    let mut painter = Painter::new(Images::synchronous(), Encoder::halfblocks());
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| view::draw(f, app, &mut painter)).unwrap();
    t
}

#[test]
fn any_size_draws_without_a_panic() {
    for pictures in [true, false] {
        let mut a = app_with(session(5, true), pictures);
        for (w, h) in [
            (1, 1),
            (2, 1),
            (1, 3),
            (5, 2),
            (10, 4),
            (30, 8),
            (59, 11),
            (61, 13),
            (200, 60),
        ] {
            render(&mut a, w, h);
            keys(&mut a, &["?"]);
            render(&mut a, w, h);
            keys(&mut a, &["esc", "z", "z", "right"]);
            for &c in &[0u16, w / 2, w.saturating_sub(1)] {
                a.update(Action::Click { col: c, row: h / 2 });
                a.update(Action::Release { col: c, row: h / 2 });
            }
            render(&mut a, w, h);
        }
    }
}

#[test]
fn snapshot_main_screen_with_a_picture() {
    let mut a = app_with(session(12, true), true);
    keys(&mut a, &["tab", "tab", "f"]);
    let t = render(&mut a, 120, 36);
    insta::assert_snapshot!("main_with_picture", t.backend());
}

#[test]
fn snapshot_blank_canvas_and_panels() {
    let mut a = app_with(session(12, true), false);
    keys(&mut a, &["d", "d"]);
    let t = render(&mut a, 120, 36);
    insta::assert_snapshot!("main_blank_canvas_orbited", t.backend());
    keys(&mut a, &["S"]);
    let t = render(&mut a, 120, 36);
    insta::assert_snapshot!("scales_panel", t.backend());
    keys(&mut a, &["m", ".", ".", "r"]);
    let t = render(&mut a, 120, 36);
    insta::assert_snapshot!("root_panel", t.backend());
}

#[test]
fn snapshot_help() {
    let mut a = app_with(session(3, true), false);
    keys(&mut a, &["?"]);
    let t = render(&mut a, 160, 48);
    let text = format!("{}", t.backend());
    for word in ["near/far", "scale", "undo", "quit"] {
        assert!(text.contains(word), "help names {word}");
    }
    insta::assert_snapshot!("help", t.backend());
}

#[test]
fn keymap_doc_is_current() {
    let want = Keymap::defaults().markdown();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/keymap.md");
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    if have != want {
        if std::env::var_os("CELCAP_UPDATE_DOCS").is_some() {
            std::fs::write(&path, &want).unwrap();
        } else {
            panic!("docs/keymap.md is out of date: run `celcap keymap --markdown > docs/keymap.md` (or this test with CELCAP_UPDATE_DOCS=1)");
        }
    }
}

#[test]
fn near_and_far_markers_differ_from_proposed_ones() {
    let mut a = app_with(session(3, true), false);
    keys(&mut a, &["tab"]);
    let t = render(&mut a, 160, 48);
    let before = format!("{}", t.backend());
    assert!(
        !before.contains('●') && !before.contains('○'),
        "only proposed bits yet"
    );
    keys(&mut a, &["f"]);
    let j = a.joint;
    let t = render(&mut a, 160, 48);
    let after = format!("{}", t.backend());
    let want = match a.bit_of(j).unwrap().0 {
        Depth::Near => '●',
        Depth::Far => '○',
    };
    assert!(after.contains(want));
}

// Markers over pictures sent with a graphics protocol (kitty, sixel), drawn through a terminal
// backend: what the terminal is actually given, not only the frame's buffer.

const MARKERS: [&str; 7] = ["●", "○", "•", "◦", "×", "◆", "+"];

/// An app on a picture with the rest pose placed, drawn with `protocol` at a fixed font size (no
/// terminal query), and three more joints moved to the picture's first three cells (the top-left
/// one holds a sixel picture's data, and the one right of it is written straight after it).
fn graphics_app(protocol: ratatui_image::picker::ProtocolType) -> (App, Painter) {
    let mut a = app_with(session(3, true), true);
    a.font = (10, 20);
    a.update(Action::Resize {
        width: 160,
        height: 48,
    });
    a.load_dims();
    let vp = a.viewport();
    let sk = a.session().skeleton.clone();
    for (k, j) in (sk.len() - 3..sk.len()).enumerate() {
        let at = vp.to_px(vp.cells.x + k as u16, vp.cells.y).unwrap();
        let e = a
            .session()
            .file
            .edit_joint(0, sk.name(j), Some(JointMark::at(at[0], at[1])));
        a.store.apply(e).unwrap();
    }
    // A fixed font of 10x20 pixels; no terminal is asked.
    let mut picker = ratatui_image::picker::Picker::halfblocks();
    picker.set_protocol_type(protocol);
    let painter = Painter::new(Images::synchronous(), Encoder::new(picker));
    (a, painter)
}

/// The cells of the joints placed on the current frame.
fn marker_cells(a: &App) -> Vec<(u16, u16)> {
    let vp = a.viewport();
    let mut v: Vec<(u16, u16)> = (0..a.session().skeleton.len())
        .filter_map(|j| a.joint_at(j).and_then(|p| vp.to_cell(p)))
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The end of a cell's symbol (a picture's escape sequences can be megabytes).
fn tail(sym: &str) -> String {
    let n = sym.chars().count();
    sym.chars().skip(n.saturating_sub(24)).collect()
}

fn draw_into(t: &mut Terminal<TestBackend>, a: &mut App, p: &mut Painter) {
    a.load_dims();
    t.draw(|f| view::draw(f, a, p)).unwrap();
}

#[test]
fn markers_over_a_kitty_picture_show_and_the_picture_stays_whole_around_them() {
    use celcap::tui::images::{KITTY_DIACRITICS, KITTY_PLACEHOLDER};
    let (mut a, mut p) = graphics_app(ratatui_image::picker::ProtocolType::Kitty);
    let mut t = Terminal::new(TestBackend::new(160, 48)).unwrap();
    draw_into(&mut t, &mut a, &mut p);
    let vp = a.viewport();
    let buf = t.backend().buffer().clone();
    // The picture was transmitted (its first cell, which a marker also sits on).
    assert!(buf[(vp.cells.x, vp.cells.y)].symbol().contains("\x1b_G"));
    let cells = marker_cells(&a);
    assert!(cells.len() >= 10, "{cells:?}");
    for &(x, y) in &cells {
        let sym = buf[(x, y)].symbol();
        let shown: String = sym.chars().rev().take(1).collect();
        assert!(
            MARKERS.contains(&shown.as_str()),
            "no marker at {x},{y}: {:?}",
            tail(sym)
        );
    }
    // Every placeholder left resolves (kitty's rules: its own diacritics, else one more than the
    // placeholder to its left with the same colour, else row 0 column 0) to its own cell of the
    // picture: nothing drawn over the picture shifts the rest of its row.
    let index = |c: char| KITTY_DIACRITICS.iter().position(|&d| d == c).unwrap();
    let mut placeholders = 0;
    for y in vp.cells.top()..vp.cells.bottom() {
        let mut left: Option<(usize, usize, ratatui::style::Color)> = None;
        for x in vp.cells.left()..vp.cells.right() {
            let c = &buf[(x, y)];
            let sym = c.symbol();
            let Some(i) = sym.find(KITTY_PLACEHOLDER) else {
                left = None;
                continue;
            };
            placeholders += 1;
            let marks: Vec<char> = sym[i..].chars().skip(1).collect();
            let at = if marks.len() >= 2 {
                (index(marks[0]), index(marks[1]))
            } else {
                match left {
                    Some((r, k, fg)) if fg == c.fg => (r, k + 1),
                    _ => (marks.first().map_or(0, |&m| index(m)), 0),
                }
            };
            let want = ((y - vp.cells.y) as usize, (x - vp.cells.x) as usize);
            assert_eq!(at, want, "the placeholder at {x},{y} shows the wrong part");
            left = Some((at.0, at.1, c.fg));
        }
    }
    assert!(placeholders > 1000, "{placeholders}");
}

#[test]
fn markers_over_a_sixel_picture_are_written_after_it_and_it_is_resent_when_one_moves() {
    let (mut a, mut p) = graphics_app(ratatui_image::picker::ProtocolType::Sixel);
    let vp = a.viewport();
    let anchor = (vp.cells.x, vp.cells.y);
    let reserved = [anchor, (anchor.0 + 1, anchor.1)];

    // What the terminal holds after a paint (cells the diff skips are never given to it).
    let mut t = Terminal::new(TestBackend::new(160, 48)).unwrap();
    draw_into(&mut t, &mut a, &mut p);
    let buf = t.backend().buffer().clone();
    assert!(
        buf[anchor].symbol().contains("\x1bP"),
        "the sixel picture is in its first cell"
    );
    let cells = marker_cells(&a);
    let shown: Vec<_> = cells
        .iter()
        .filter(|c| !reserved.contains(c))
        .copied()
        .collect();
    assert!(shown.len() >= 10, "{cells:?}");
    for &(x, y) in &shown {
        assert!(
            MARKERS.contains(&buf[(x, y)].symbol()),
            "no marker at {x},{y}: {:?}",
            tail(buf[(x, y)].symbol())
        );
    }

    // The bytes: a marker moving on leaves a cell the picture must cover again, so the picture is
    // sent again and the markers after it; nothing changing sends nothing of the picture.
    let out = std::rc::Rc::new(std::cell::RefCell::new(Vec::<u8>::new()));
    #[derive(Clone)]
    struct Sink(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);
    impl std::io::Write for Sink {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.borrow_mut().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut t = Terminal::with_options(
        ratatui::backend::CrosstermBackend::new(Sink(out.clone())),
        ratatui::TerminalOptions {
            viewport: ratatui::Viewport::Fixed(ratatui::layout::Rect::new(0, 0, 160, 48)),
        },
    )
    .unwrap();
    let mut paint = |a: &mut App, p: &mut Painter| -> String {
        out.borrow_mut().clear();
        a.load_dims();
        t.draw(|f| view::draw(f, a, p)).unwrap();
        String::from_utf8_lossy(&out.borrow()).into_owned()
    };
    let first = paint(&mut a, &mut p);
    assert!(first.contains("\x1bP"));
    let again = paint(&mut a, &mut p);
    assert!(
        !again.contains("\x1bP"),
        "the picture is sent again for nothing"
    );
    assert!(
        MARKERS.iter().all(|m| !again.contains(m)),
        "markers written again for nothing"
    );
    // Move the selected joint four cells right and down (a click places it there).
    let j = a.joint;
    let (x, y) = a.viewport().to_cell(a.joint_at(j).unwrap()).unwrap();
    a.update(Action::Click {
        col: x + 4,
        row: y + 4,
    });
    a.update(Action::Release {
        col: x + 4,
        row: y + 4,
    });
    assert_eq!(
        a.viewport().to_cell(a.joint_at(j).unwrap()),
        Some((x + 4, y + 4))
    );
    let moved = paint(&mut a, &mut p);
    let at = moved
        .find("\x1bP")
        .expect("the picture is sent again when a marker leaves a cell");
    let after = &moved[at..];
    let n = marker_cells(&a)
        .iter()
        .filter(|c| !reserved.contains(c))
        .count();
    let written = MARKERS
        .iter()
        .map(|m| after.matches(m).count())
        .sum::<usize>();
    assert!(
        written >= n,
        "{written} markers written after the picture, {n} to show"
    );
}

/// Every default key (and a few unbound ones): what the resize stress presses.
const STRESS_KEYS: &[&str] = &[
    ".",
    ",",
    ">",
    "<",
    "n",
    "N",
    "home",
    "end",
    "space",
    "k",
    "c",
    "C",
    "tab",
    "backtab",
    "enter",
    "left",
    "right",
    "up",
    "down",
    "shift-left",
    "shift-right",
    "shift-up",
    "shift-down",
    "f",
    "o",
    "x",
    "delete",
    "z",
    "Z",
    "H",
    "J",
    "K",
    "L",
    "a",
    "d",
    "w",
    "s",
    "v",
    "p",
    "[",
    "]",
    "-",
    "+",
    "=",
    "{",
    "}",
    "e",
    "m",
    "r",
    "S",
    "u",
    "U",
    "ctrl-z",
    "ctrl-r",
    "ctrl-y",
    "ctrl-s",
    "?",
    "f1",
    "q",
    "esc",
    "pagedown",
    "pageup",
    "j",
    "b",
    "y",
];

/// One thing that happens to the UI.
#[derive(Debug, Clone)]
enum Stress {
    Key(usize),
    Resize(u16, u16),
    Click(u16, u16),
    Drag(u16, u16),
    Release(u16, u16),
    Scroll(i32),
    Tick,
}

fn side(max: u16) -> impl proptest::strategy::Strategy<Value = u16> {
    use proptest::prelude::*;
    prop_oneof![Just(0u16), Just(1), 2u16..8, 8u16..80, Just(max)]
}

fn stress() -> impl proptest::strategy::Strategy<Value = Stress> {
    use proptest::prelude::*;
    prop_oneof![
        4 => (0..STRESS_KEYS.len()).prop_map(Stress::Key),
        3 => (side(300), side(100)).prop_map(|(w, h)| Stress::Resize(w, h)),
        1 => (0u16..320, 0u16..110).prop_map(|(c, r)| Stress::Click(c, r)),
        1 => (0u16..320, 0u16..110).prop_map(|(c, r)| Stress::Drag(c, r)),
        1 => (0u16..320, 0u16..110).prop_map(|(c, r)| Stress::Release(c, r)),
        1 => prop_oneof![Just(-1), Just(1)].prop_map(Stress::Scroll),
        1 => Just(Stress::Tick),
    ]
}

/// What must hold after any event at any size: indices in range, every rectangle of the layout
/// inside the screen, the picture's view inside the frame, every mark a finite pixel.
fn consistent(app: &App) -> Result<(), String> {
    let (w, h) = app.size;
    let inside = |r: ratatui::layout::Rect, what: &str| {
        if r.right() <= w && r.bottom() <= h {
            Ok(())
        } else {
            Err(format!("{what} {r:?} outside {w}x{h}"))
        }
    };
    if app.frame >= app.frame_count() {
        return Err(format!("frame {} of {}", app.frame, app.frame_count()));
    }
    if app.joint >= app.session().skeleton.len() {
        return Err(format!("joint {}", app.joint));
    }
    if app.zoom >= celcap::tui::app::ZOOMS.len() {
        return Err(format!("zoom {}", app.zoom));
    }
    let g = app.geometry();
    inside(g.frame_outer, "frame")?;
    inside(g.panel, "panel")?;
    inside(g.preview, "preview")?;
    inside(g.timeline, "timeline")?;
    inside(g.status, "status")?;
    let vp = app.viewport();
    inside(vp.cells, "picture")?;
    if !vp.region.iter().all(|x| x.is_finite()) {
        return Err(format!("region {:?}", vp.region));
    }
    if !app.cursor.iter().all(|x| x.is_finite()) {
        return Err(format!("cursor {:?}", app.cursor));
    }
    for (f, fa) in &app.session().file.frames {
        for (name, m) in &fa.joints {
            if m.at.is_some_and(|p| !p.iter().all(|x| x.is_finite())) {
                return Err(format!("frame {f} {name}: {m:?}"));
            }
        }
    }
    Ok(())
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config::with_cases(48))]

    /// Random keys, clicks and ticks interleaved with resizes down to 0x0, 1xN, Nx1 and up to
    /// 300x100, drawing after each: no panic, and the state stays consistent. Then back at
    /// 160x48 the UI still edits: a nudge moves the selected joint.
    #[test]
    fn resizes_between_random_events_never_break_the_ui(
        pictures in proptest::bool::ANY,
        events in proptest::collection::vec(stress(), 1..120),
    ) {
        let mut a = app_with(session(5, true), pictures);
        let mut painter = Painter::new(Images::synchronous(), Encoder::halfblocks());
        for ev in events {
            match ev {
                Stress::Key(k) => a.update(Action::Key(Key::parse(STRESS_KEYS[k]).unwrap())),
                Stress::Resize(w, h) => a.update(Action::Resize { width: w, height: h }),
                Stress::Click(col, row) => a.update(Action::Click { col, row }),
                Stress::Drag(col, row) => a.update(Action::Drag { col, row }),
                Stress::Release(col, row) => a.update(Action::Release { col, row }),
                Stress::Scroll(d) => a.update(Action::Scroll(d)),
                Stress::Tick => a.update(Action::Tick),
            }
            a.load_dims();
            let (w, h) = a.size;
            let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
            t.draw(|f| view::draw(f, &a, &mut painter)).unwrap();
            consistent(&a).map_err(proptest::test_runner::TestCaseError::fail)?;
        }
        // Back to a normal size, out of the help and at the picture's own scale: a placed joint
        // moves one pixel right.
        a.update(Action::Resize { width: 160, height: 48 });
        keys(&mut a, &["esc", "Z", "Z", "Z", "Z", "Z", "Z"]);
        a.help = None;
        let name = a.joint_name();
        if let Some(p0) = mark(&a, &name).and_then(|m| m.at) {
            keys(&mut a, &["right"]);
            let p1 = mark(&a, &name).unwrap().at.unwrap();
            proptest::prop_assert!(close(p1, [p0[0] + 1.0, p0[1]]), "{:?} -> {:?}", p0, p1);
        }
        let mut t = Terminal::new(TestBackend::new(160, 48)).unwrap();
        t.draw(|f| view::draw(f, &a, &mut painter)).unwrap();
        consistent(&a).map_err(proptest::test_runner::TestCaseError::fail)?;
    }
}
