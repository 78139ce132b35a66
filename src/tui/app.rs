//! The application state and `update(state, Action)`: everything the UI does, testable without a
//! terminal. Drawing reads this state ([`super::view`]); the event loop turns terminal events into
//! [`Action`]s ([`super::run`]).

use std::collections::HashMap;
use std::path::PathBuf;

use ratatui::layout::{Constraint, Direction, Layout, Rect};

use super::commands::{CommandId, COMMANDS};
use super::keymap::{Key, Keymap};
use super::store::Store;
use crate::session::{BitSource, JointMark, RootRange, RootStrategy};
use crate::solve::{Depth, OrbitCamera, Solved};

/// What happens to the application: a key, a command, the mouse, time, a resize.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    Key(Key),
    Command(CommandId),
    /// Left button pressed at a cell.
    Click {
        col: u16,
        row: u16,
    },
    /// Moved with the left button held.
    Drag {
        col: u16,
        row: u16,
    },
    /// Left button released.
    Release {
        col: u16,
        row: u16,
    },
    /// Mouse wheel: -1 up, +1 down.
    Scroll(i32),
    Resize {
        width: u16,
        height: u16,
    },
    /// Time passes (playback).
    Tick,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    Joints,
    Scales,
    Root,
}

/// A joint being dragged with the mouse: shown where it is, applied as one edit on release.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragState {
    pub joint: usize,
    pub at: [f64; 2],
}

/// The screen's parts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Geometry {
    pub frame_outer: Rect,
    /// Inside the frame view's border.
    pub frame: Rect,
    pub panel: Rect,
    pub preview: Rect,
    pub timeline: Rect,
    pub status: Rect,
}

/// How image pixels map to cells in the frame view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewport {
    /// The cells the picture occupies.
    pub cells: Rect,
    /// The image region shown: x0, y0, width, height in image pixels.
    pub region: [f64; 4],
}

impl Viewport {
    /// Image pixels per cell, horizontally and vertically.
    pub fn px_per_cell(&self) -> (f64, f64) {
        (
            self.region[2] / self.cells.width.max(1) as f64,
            self.region[3] / self.cells.height.max(1) as f64,
        )
    }

    /// The cell showing an image pixel, if it is in view.
    pub fn to_cell(&self, p: [f64; 2]) -> Option<(u16, u16)> {
        let (sx, sy) = self.px_per_cell();
        let c = ((p[0] - self.region[0]) / sx).floor();
        let r = ((p[1] - self.region[1]) / sy).floor();
        if !(c.is_finite() && r.is_finite()) || c < 0.0 || r < 0.0 {
            return None;
        }
        let (c, r) = (c as u64, r as u64);
        if c >= self.cells.width as u64 || r >= self.cells.height as u64 {
            return None;
        }
        Some((self.cells.x + c as u16, self.cells.y + r as u16))
    }

    /// The image pixel at the middle of a cell (None outside the picture).
    pub fn to_px(&self, col: u16, row: u16) -> Option<[f64; 2]> {
        if !self
            .cells
            .contains(ratatui::layout::Position::new(col, row))
        {
            return None;
        }
        let (sx, sy) = self.px_per_cell();
        Some([
            self.region[0] + (col - self.cells.x) as f64 * sx + sx / 2.0,
            self.region[1] + (row - self.cells.y) as f64 * sy + sy / 2.0,
        ])
    }
}

/// The zoom levels of the magnifier.
pub const ZOOMS: [f64; 6] = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0];

pub struct App {
    pub store: Box<dyn Store>,
    pub keymap: Keymap,
    pub frame: usize,
    /// The selected joint (a skeleton joint index).
    pub joint: usize,
    /// The keyboard cursor (image pixels), used for joints not placed yet.
    pub cursor: [f64; 2],
    pub zoom: usize,
    /// Centre of the magnifier (image pixels).
    pub zoom_center: [f64; 2],
    pub camera: OrbitCamera,
    pub panel: Panel,
    pub scale_row: usize,
    pub root_row: usize,
    pub mark: Option<usize>,
    /// Help shown, scrolled by this many lines.
    pub help: Option<u16>,
    pub playing: bool,
    pub status: String,
    pub quit: bool,
    quit_asked: bool,
    pub solved: Option<Solved>,
    /// Per frame: missing joints on a key frame, or clamped bones.
    pub problems: Vec<bool>,
    pub size: (u16, u16),
    /// Font size in pixels (width, height) the picture is laid out with.
    pub font: (u16, u16),
    pub drag: Option<DragState>,
    dims: HashMap<PathBuf, Option<(u32, u32)>>,
    blank: (u32, u32),
    /// Edits since start (to redraw what depends on them).
    pub revision: u64,
}

impl App {
    pub fn new(store: Box<dyn Store>, keymap: Keymap) -> App {
        let blank = blank_canvas(store.session());
        let mut app = App {
            keymap,
            frame: 0,
            joint: 0,
            cursor: [0.0, 0.0],
            zoom: 0,
            zoom_center: [0.0, 0.0],
            camera: OrbitCamera::default(),
            panel: Panel::Joints,
            scale_row: 0,
            root_row: 0,
            mark: None,
            help: None,
            playing: false,
            status: "? for help".into(),
            quit: false,
            quit_asked: false,
            solved: None,
            problems: Vec::new(),
            size: (80, 24),
            font: (10, 20),
            drag: None,
            dims: HashMap::new(),
            blank,
            revision: 0,
            store,
        };
        app.joint = app.skeleton_click_order().first().copied().unwrap_or(0);
        app.load_dims();
        app.resolve();
        app.select_first_unplaced();
        let (w, h) = app.image_size();
        app.zoom_center = [w as f64 / 2.0, h as f64 / 2.0];
        app
    }

    pub fn session(&self) -> &crate::session::Session {
        self.store.session()
    }

    fn skeleton_click_order(&self) -> Vec<usize> {
        let s = &self.session().skeleton;
        if s.click_order.len() == s.len() {
            s.click_order.clone()
        } else {
            (0..s.len()).collect()
        }
    }

    pub fn frame_count(&self) -> usize {
        self.session().frame_count.max(1)
    }

    pub fn joint_name(&self) -> String {
        self.session()
            .skeleton
            .joints
            .get(self.joint)
            .map(|j| j.name.clone())
            .unwrap_or_default()
    }

    /// The bones clamped on the current frame (drawn longer than their scaled 3D length).
    pub fn frame_clamps(&self) -> &[crate::solve::Clamp] {
        self.solved
            .as_ref()
            .and_then(|x| x.solution.poses.get(self.frame))
            .map_or(&[], |p| p.clamped.as_slice())
    }

    /// The joints whose clicks on the current frame the solve took for slips (off their track for
    /// this frame alone) and left out ([`Solved::slips`]).
    pub fn frame_slips(&self) -> Vec<usize> {
        self.solved.as_ref().map_or(Vec::new(), |x| {
            x.slips
                .iter()
                .filter(|&&(f, _)| f == self.frame)
                .map(|&(_, j)| j)
                .collect()
        })
    }

    /// The mark of a joint on the current frame.
    pub fn mark_of(&self, joint: usize) -> Option<JointMark> {
        let s = self.session();
        let name = &s.skeleton.joints.get(joint)?.name;
        s.file.mark(self.frame, name).copied()
    }

    /// Where a joint is drawn on this frame (a drag in progress wins).
    pub fn joint_at(&self, joint: usize) -> Option<[f64; 2]> {
        if let Some(d) = self.drag {
            if d.joint == joint {
                return Some(d.at);
            }
        }
        self.mark_of(joint).and_then(|m| m.at)
    }

    /// The cursor: the selected joint where it is placed, else the keyboard cursor.
    pub fn cursor_at(&self) -> [f64; 2] {
        self.joint_at(self.joint).unwrap_or(self.cursor)
    }

    /// The size of the current frame's picture, or of the blank canvas.
    pub fn image_size(&self) -> (u32, u32) {
        match self.store.frame_image(self.frame) {
            Some(p) => self.dims.get(&p).copied().flatten().unwrap_or(self.blank),
            None => self.blank,
        }
    }

    /// Reads picture sizes (headers only) for the current frame. Called before drawing.
    pub fn load_dims(&mut self) {
        if let Some(p) = self.store.frame_image(self.frame) {
            self.dims
                .entry(p)
                .or_insert_with_key(|p| image::image_dimensions(p).ok());
        }
    }

    /// The bit a joint has on this frame and who set it (the solve proposes the missing ones).
    pub fn bit_of(&self, joint: usize) -> Option<(Depth, BitSource)> {
        self.session().skeleton.joints.get(joint)?.parent?;
        if let Some((d, BitSource::User)) = self.mark_of(joint).and_then(|m| m.depth) {
            return Some((d, BitSource::User));
        }
        let sol = &self.solved.as_ref()?.solution;
        let d = *sol.bits.get(self.frame)?.get(joint)?;
        Some((d, BitSource::Proposed))
    }

    /// Re-solves the shot after an edit.
    pub fn resolve(&mut self) {
        self.revision += 1;
        let s = self.store.session();
        self.solved = s.solve();
        let n = s.frame_count;
        let names: Vec<&str> = s.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        let mut slipped = vec![false; n];
        for &(f, _) in self.solved.as_ref().map_or(&[][..], |x| &x.slips[..]) {
            if let Some(b) = slipped.get_mut(f) {
                *b = true;
            }
        }
        self.problems = (0..n)
            .map(|f| {
                let clamped = self
                    .solved
                    .as_ref()
                    .and_then(|x| x.solution.poses.get(f))
                    .is_some_and(|p| !p.clamped.is_empty());
                let missing =
                    s.file.frames.get(&f).is_some_and(|fa| {
                        fa.key && names.iter().any(|n| !fa.joints.contains_key(*n))
                    });
                clamped || missing || slipped[f]
            })
            .collect();
    }

    /// The screen layout for the current size.
    pub fn geometry(&self) -> Geometry {
        let area = Rect::new(0, 0, self.size.0, self.size.1);
        let [main, timeline, status] = Layout::default()
            .direction(Direction::Vertical)
            .constraints([
                Constraint::Min(0),
                Constraint::Length(if area.height >= 12 { 3 } else { 0 }),
                Constraint::Length(1),
            ])
            .areas(area);
        let side_w = if main.width >= 60 {
            (main.width * 2 / 5).min(56)
        } else {
            0
        };
        let [frame_outer, side] = Layout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Min(0), Constraint::Length(side_w)])
            .areas(main);
        let [panel, preview] = Layout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Percentage(55), Constraint::Percentage(45)])
            .areas(side);
        let frame = if frame_outer.width >= 3 && frame_outer.height >= 3 {
            Rect::new(
                frame_outer.x + 1,
                frame_outer.y + 1,
                frame_outer.width - 2,
                frame_outer.height - 2,
            )
        } else {
            frame_outer
        };
        Geometry {
            frame_outer,
            frame,
            panel,
            preview,
            timeline,
            status,
        }
    }

    /// The image region shown (the whole picture, or the magnifier's) in image pixels.
    pub fn region(&self) -> [f64; 4] {
        let (w, h) = self.image_size();
        let (w, h) = (w.max(1) as f64, h.max(1) as f64);
        let z = ZOOMS[self.zoom.min(ZOOMS.len() - 1)];
        if z <= 1.0 {
            return [0.0, 0.0, w, h];
        }
        let (rw, rh) = (w / z, h / z);
        let x0 = (self.zoom_center[0] - rw / 2.0).clamp(0.0, w - rw);
        let y0 = (self.zoom_center[1] - rh / 2.0).clamp(0.0, h - rh);
        [x0, y0, rw, rh]
    }

    /// How the picture sits in the frame view: fitted, keeping its aspect at the font size.
    pub fn viewport(&self) -> Viewport {
        let area = self.geometry().frame;
        let region = self.region();
        let (fw, fh) = (self.font.0.max(1) as f64, self.font.1.max(1) as f64);
        if area.width == 0 || area.height == 0 {
            return Viewport {
                cells: Rect::new(area.x, area.y, 0, 0),
                region,
            };
        }
        // Image pixels per screen pixel so that the region fits.
        let s = (region[2] / (area.width as f64 * fw)).max(region[3] / (area.height as f64 * fh));
        let cols = ((region[2] / (s * fw)).round() as u16).clamp(1, area.width);
        let rows = ((region[3] / (s * fh)).round() as u16).clamp(1, area.height);
        Viewport {
            cells: Rect::new(
                area.x + (area.width - cols) / 2,
                area.y + (area.height - rows) / 2,
                cols,
                rows,
            ),
            region,
        }
    }

    // ----- update -----

    /// Applies an action.
    pub fn update(&mut self, action: Action) {
        match action {
            Action::Key(k) => {
                if let Some(scroll) = self.help {
                    // The help takes the keys it scrolls with; anything else closes it (its own
                    // key, esc, q) or passes through.
                    use ratatui::crossterm::event::KeyCode;
                    match k.code {
                        KeyCode::Down | KeyCode::Char('j') => self.help = Some(scroll + 1),
                        KeyCode::Up | KeyCode::Char('k') => {
                            self.help = Some(scroll.saturating_sub(1))
                        }
                        KeyCode::PageDown => self.help = Some(scroll + 10),
                        KeyCode::PageUp => self.help = Some(scroll.saturating_sub(10)),
                        _ => self.help = None,
                    }
                    return;
                }
                match self.keymap.lookup(&k) {
                    Some(id) => self.update(Action::Command(id)),
                    None => {
                        if k.code == ratatui::crossterm::event::KeyCode::Esc {
                            self.mark = None;
                            self.drag = None;
                            self.status.clear();
                        } else {
                            self.status =
                                format!("{} is not bound to anything (? for help)", k.name());
                        }
                    }
                }
            }
            Action::Command(id) => {
                if id.command().name != "quit" {
                    self.quit_asked = false;
                }
                (COMMANDS[id.0].run)(self)
            }
            Action::Click { col, row } => self.click(col, row),
            Action::Drag { col, row } => {
                if let (Some(d), Some(p)) = (self.drag, self.viewport().to_px(col, row)) {
                    self.drag = Some(DragState { at: p, ..d });
                }
            }
            Action::Release { col, row } => {
                if let Some(d) = self.drag.take() {
                    let at = self.viewport().to_px(col, row).unwrap_or(d.at);
                    self.set_position(d.joint, at);
                }
            }
            Action::Scroll(d) => self.step_frame(d as i64),
            Action::Resize { width, height } => self.size = (width, height),
            Action::Tick => {
                if self.playing {
                    let n = self.frame_count();
                    self.frame = (self.frame + 1) % n;
                    self.after_frame_change();
                }
            }
        }
    }

    fn click(&mut self, col: u16, row: u16) {
        self.help = None;
        let g = self.geometry();
        let pos = ratatui::layout::Position::new(col, row);
        if g.timeline.contains(pos) && g.timeline.width > 0 {
            let n = self.frame_count();
            let rel = (col - g.timeline.x) as usize;
            let f = rel * n / g.timeline.width as usize;
            self.goto_frame(f.min(n - 1));
            return;
        }
        let vp = self.viewport();
        let Some(p) = vp.to_px(col, row) else {
            return;
        };
        // A joint under the pointer (within a cell) is picked up; else the selected one moves here.
        let (sx, sy) = vp.px_per_cell();
        let hit = (0..self.session().skeleton.len())
            .filter_map(|j| self.joint_at(j).map(|q| (j, q)))
            .filter(|(_, q)| ((q[0] - p[0]) / sx).abs() <= 1.0 && ((q[1] - p[1]) / sy).abs() <= 1.0)
            .min_by(|a, b| {
                let da = (a.1[0] - p[0]).hypot(a.1[1] - p[1]);
                let db = (b.1[0] - p[0]).hypot(b.1[1] - p[1]);
                da.total_cmp(&db)
            });
        match hit {
            Some((j, q)) => {
                self.joint = j;
                self.drag = Some(DragState { joint: j, at: q });
                self.status = format!("{}: drag to move", self.joint_name());
            }
            None => {
                let was_placed = self.joint_at(self.joint).is_some();
                self.cursor = p;
                self.set_position(self.joint, p);
                if !was_placed {
                    self.advance_to_unplaced();
                }
            }
        }
    }

    // ----- edits -----

    fn apply(&mut self, edit: crate::session::Edit) -> bool {
        match self.store.apply(edit) {
            Ok(changed) => {
                if changed {
                    self.resolve();
                }
                changed
            }
            Err(e) => {
                self.status = format!("edit not saved: {e}");
                self.resolve();
                false
            }
        }
    }

    /// Places or moves a joint on this frame, keeping its bit and occlusion.
    fn set_position(&mut self, joint: usize, at: [f64; 2]) {
        let name = self.session().skeleton.name(joint).to_string();
        let old = self.mark_of(joint);
        let mark = JointMark {
            at: Some([round3(at[0]), round3(at[1])]),
            depth: old.and_then(|m| m.depth),
            occluded: old.is_some_and(|m| m.occluded),
        };
        let e = self
            .session()
            .file
            .edit_joint(self.frame, &name, Some(mark));
        if self.apply(e) {
            self.status = format!(
                "{name} at {:.1}, {:.1}",
                mark.at.unwrap()[0],
                mark.at.unwrap()[1]
            );
        }
    }

    pub fn place(&mut self) {
        if self.mark_of(self.joint).and_then(|m| m.at).is_some() {
            self.advance_to_unplaced();
            return;
        }
        let at = self.cursor;
        self.set_position(self.joint, at);
        self.advance_to_unplaced();
    }

    pub fn nudge(&mut self, dx: f64, dy: f64) {
        let z = ZOOMS[self.zoom.min(ZOOMS.len() - 1)];
        let (dx, dy) = (dx / z, dy / z);
        let (w, h) = self.image_size();
        match self.mark_of(self.joint).and_then(|m| m.at) {
            Some(p) => {
                let q = [p[0] + dx, p[1] + dy];
                self.set_position(self.joint, q);
            }
            None => {
                self.cursor = [
                    (self.cursor[0] + dx).clamp(0.0, w as f64),
                    (self.cursor[1] + dy).clamp(0.0, h as f64),
                ];
                self.status = format!(
                    "cursor {:.1}, {:.1}: enter places {}",
                    self.cursor[0],
                    self.cursor[1],
                    self.joint_name()
                );
            }
        }
        self.follow_with_magnifier();
    }

    pub fn flip_bit(&mut self) {
        if let Some(current) = self.bit_to_set() {
            self.set_bit(current.map_or(Depth::Far, |b| b.0).flipped());
        }
    }

    /// Keeps the selected joint's proposed near/far bit as the user's own.
    pub fn keep_bit(&mut self) {
        match self.bit_to_set() {
            Some(Some((d, BitSource::Proposed))) => self.set_bit(d),
            Some(Some((_, BitSource::User))) => {
                self.status = format!(
                    "{}: the bit is already yours (f flips it)",
                    self.joint_name()
                )
            }
            Some(None) => self.status = format!("{}: no bit proposed yet", self.joint_name()),
            None => {}
        }
    }

    /// The selected joint's bit, when it can be given one (else why not, in the status line).
    fn bit_to_set(&mut self) -> Option<Option<(Depth, BitSource)>> {
        let j = self.joint;
        let name = self.joint_name();
        if self.session().skeleton.joints[j].parent.is_none() {
            self.status = format!("{name} is the root: it has no near/far bit (see root depth: r)");
            return None;
        }
        if self.mark_of(j).is_none() {
            self.status = format!("place {name} first");
            return None;
        }
        Some(self.bit_of(j))
    }

    /// Makes `new` the selected (placed) joint's bit, the user's.
    fn set_bit(&mut self, new: Depth) {
        let name = self.joint_name();
        let Some(mark) = self.mark_of(self.joint) else {
            return;
        };
        let m = JointMark {
            depth: Some((new, BitSource::User)),
            ..mark
        };
        let e = self.session().file.edit_joint(self.frame, &name, Some(m));
        if self.apply(e) {
            self.status = format!("{name}: {}", bit_words(new));
        }
    }

    /// Goes to the proposed bit the solve is least sure of and asks about it.
    pub fn ask_bit(&mut self) {
        let Some((f, j, d)) = self.session().most_doubtful_bit() else {
            self.status = "no proposed bit to ask about: those out of the picture plane are sure \
                           (or yours)"
                .into();
            return;
        };
        self.goto_frame(f);
        self.select_joint(j);
        let sk = &self.session().skeleton;
        let parent = sk.joints[j].parent.map_or("", |p| sk.name(p)).to_string();
        self.status = format!(
            "{}: nearer or farther than {parent}? proposed {} (y keeps it, f flips it)",
            self.joint_name(),
            bit_words(d)
        );
    }

    pub fn toggle_occluded(&mut self) {
        let name = self.joint_name();
        let m = match self.mark_of(self.joint) {
            Some(m) => JointMark {
                occluded: !m.occluded,
                ..m
            },
            None => JointMark {
                at: None,
                depth: None,
                occluded: true,
            },
        };
        let new = if m.at.is_none() && !m.occluded {
            None
        } else {
            Some(m)
        };
        let e = self.session().file.edit_joint(self.frame, &name, new);
        if self.apply(e) {
            self.status = format!(
                "{name}: {}",
                if m.occluded { "occluded" } else { "visible" }
            );
        }
    }

    pub fn delete_joint(&mut self) {
        let name = self.joint_name();
        if self.mark_of(self.joint).is_none() {
            self.status = format!("{name} is not placed on this frame");
            return;
        }
        let e = self.session().file.edit_joint(self.frame, &name, None);
        if self.apply(e) {
            self.status = format!("{name} removed from frame {}", self.frame);
        }
    }

    pub fn toggle_key(&mut self) {
        let k = self.session().file.is_key(self.frame);
        let e = self.session().file.edit_key(self.frame, !k);
        if self.apply(e) {
            self.status = format!(
                "frame {} {}",
                self.frame,
                if k {
                    "is no longer a key frame"
                } else {
                    "is a key frame"
                }
            );
        }
    }

    pub fn copy_from(&mut self, key: bool) {
        let f = self.frame;
        let src = if key {
            self.session()
                .file
                .key_frames()
                .into_iter()
                .rev()
                .find(|&k| k < f)
        } else {
            f.checked_sub(1)
        };
        let Some(src) = src else {
            self.status = format!(
                "no {} before this one",
                if key { "key frame" } else { "frame" }
            );
            return;
        };
        if self
            .session()
            .file
            .frames
            .get(&src)
            .is_none_or(|a| a.joints.is_empty())
        {
            self.status = format!("frame {src} has no joints to copy");
            return;
        }
        let e = self.session().file.edit_copy_frame(src, f);
        if self.apply(e) {
            self.status = format!("copied frame {src}'s joints");
        }
    }

    pub fn undo(&mut self) {
        match self.store.undo() {
            Ok(true) => {
                self.resolve();
                self.status = "undone".into();
            }
            Ok(false) => self.status = "nothing to undo".into(),
            Err(e) => self.status = format!("undo failed: {e}"),
        }
    }

    pub fn redo(&mut self) {
        match self.store.redo() {
            Ok(true) => {
                self.resolve();
                self.status = "redone".into();
            }
            Ok(false) => self.status = "nothing to redo".into(),
            Err(e) => self.status = format!("redo failed: {e}"),
        }
    }

    pub fn save(&mut self) {
        self.status = match self.store.save() {
            Ok(()) => "saved".into(),
            Err(e) => format!("save failed: {e} (your edits are still in the journal)"),
        };
    }

    pub fn quit(&mut self) {
        match self.store.save() {
            Ok(()) => self.quit = true,
            Err(e) => {
                if self.quit_asked {
                    self.quit = true;
                } else {
                    self.quit_asked = true;
                    self.status = format!(
                        "save failed: {e}. q again quits anyway (edits stay in the journal)"
                    );
                }
            }
        }
    }

    pub fn toggle_help(&mut self) {
        self.help = match self.help {
            Some(_) => None,
            None => Some(0),
        };
    }

    pub fn toggle_play(&mut self) {
        self.playing = !self.playing;
        self.status = if self.playing {
            "playing (space stops)"
        } else {
            "stopped"
        }
        .into();
    }

    // ----- navigation -----

    pub fn goto_frame(&mut self, f: usize) {
        self.frame = f.min(self.frame_count() - 1);
        self.after_frame_change();
    }

    pub fn step_frame(&mut self, d: i64) {
        let n = self.frame_count() as i64;
        let f = (self.frame as i64 + d).clamp(0, n - 1);
        self.goto_frame(f as usize);
    }

    fn after_frame_change(&mut self) {
        self.drag = None;
        self.load_dims();
        if self.joint_at(self.joint).is_none() {
            self.cursor = self.guess_position(self.joint);
        }
        self.follow_with_magnifier();
    }

    pub fn jump_key(&mut self, forward: bool) {
        let keys = self.session().file.key_frames();
        let f = self.frame;
        let t = if forward {
            keys.into_iter().find(|&k| k > f)
        } else {
            keys.into_iter().rev().find(|&k| k < f)
        };
        match t {
            Some(k) => self.goto_frame(k),
            None => self.status = "no more key frames that way".into(),
        }
    }

    pub fn jump_problem(&mut self, forward: bool) {
        let f = self.frame;
        let t = if forward {
            (f + 1..self.problems.len()).find(|&i| self.problems[i])
        } else {
            (0..f).rev().find(|&i| self.problems[i])
        };
        match t {
            Some(k) => {
                self.goto_frame(k);
                self.status = self.problem_text();
            }
            None => self.status = "no more problems that way".into(),
        }
    }

    /// What is wrong on the current frame, in words.
    pub fn problem_text(&self) -> String {
        let s = self.session();
        let mut parts = Vec::new();
        if let Some(p) = self
            .solved
            .as_ref()
            .and_then(|x| x.solution.poses.get(self.frame))
        {
            for c in &p.clamped {
                parts.push(format!(
                    "{} drawn {:.0}px ({}) too long",
                    s.skeleton.name(c.joint),
                    c.excess_px,
                    c.excess_text(0)
                ));
            }
        }
        for j in self.frame_slips() {
            parts.push(format!(
                "{} placed far off its track (a slip?), left out of the 3D",
                s.skeleton.name(j)
            ));
        }
        if let Some(fa) = s.file.frames.get(&self.frame) {
            if fa.key {
                let missing = s
                    .skeleton
                    .joints
                    .iter()
                    .filter(|j| !fa.joints.contains_key(&j.name))
                    .count();
                if missing > 0 {
                    parts.push(format!("{missing} joints not placed"));
                }
            }
        }
        parts.join("; ")
    }

    pub fn select_joint_step(&mut self, d: i64) {
        let order = self.skeleton_click_order();
        if order.is_empty() {
            return;
        }
        let i = order.iter().position(|&j| j == self.joint).unwrap_or(0) as i64;
        let n = order.len() as i64;
        let k = (i + d).rem_euclid(n) as usize;
        self.select_joint(order[k]);
    }

    fn select_joint(&mut self, j: usize) {
        self.joint = j;
        if self.joint_at(j).is_none() {
            self.cursor = self.guess_position(j);
        }
        self.status = match self.joint_at(j) {
            Some(_) => self.joint_name(),
            None => format!(
                "{}: not placed (arrows move the cursor, enter places)",
                self.joint_name()
            ),
        };
        self.follow_with_magnifier();
    }

    fn select_first_unplaced(&mut self) {
        let order = self.skeleton_click_order();
        if let Some(&j) = order.iter().find(|&&j| self.mark_of(j).is_none()) {
            self.joint = j;
        }
        if self.joint_at(self.joint).is_none() {
            self.cursor = self.guess_position(self.joint);
        }
    }

    /// After placing: the next joint in click order with no mark on this frame.
    fn advance_to_unplaced(&mut self) {
        let order = self.skeleton_click_order();
        let i = order.iter().position(|&j| j == self.joint).unwrap_or(0);
        let n = order.len();
        let next = (1..=n)
            .map(|k| order[(i + k) % n])
            .find(|&j| self.mark_of(j).is_none());
        match next {
            Some(j) => {
                let placed = self.status.clone();
                self.select_joint(j);
                self.status = format!("{placed}; next: {}", self.joint_name());
            }
            None => {
                self.status = format!("all joints placed on frame {}", self.frame);
            }
        }
    }

    /// Where a joint not placed on this frame probably is: where it was on the nearest frame
    /// that has it, else near its parent, else the picture's centre.
    fn guess_position(&self, joint: usize) -> [f64; 2] {
        let s = self.session();
        let name = s.skeleton.name(joint);
        let f = self.frame;
        let near = s
            .file
            .frames
            .range(..f)
            .rev()
            .chain(s.file.frames.range(f + 1..))
            .find_map(|(_, fa)| fa.joints.get(name).and_then(|m| m.at));
        if let Some(p) = near {
            return p;
        }
        if let Some(p) = s.skeleton.joints[joint]
            .parent
            .and_then(|p| self.joint_at(p))
        {
            return p;
        }
        let (w, h) = self.image_size();
        [w as f64 / 2.0, h as f64 / 2.0]
    }

    // ----- view -----

    pub fn zoom_by(&mut self, inn: bool) {
        if inn {
            if self.zoom + 1 < ZOOMS.len() {
                self.zoom += 1;
            }
            self.zoom_center = self.cursor_at();
        } else {
            self.zoom = self.zoom.saturating_sub(1);
        }
        self.status = format!("zoom x{}", ZOOMS[self.zoom]);
    }

    pub fn pan_by(&mut self, dx: f64, dy: f64) {
        if self.zoom == 0 {
            self.status = "zoom in first (z)".into();
            return;
        }
        let r = self.region();
        let (w, h) = self.image_size();
        self.zoom_center = [
            (r[0] + r[2] / 2.0 + dx * r[2] / 4.0).clamp(0.0, w as f64),
            (r[1] + r[3] / 2.0 + dy * r[3] / 4.0).clamp(0.0, h as f64),
        ];
    }

    /// Keeps the cursor inside the magnifier: recentres when it nears the edge (not on every
    /// nudge, so the picture stays put while nudging).
    fn follow_with_magnifier(&mut self) {
        if self.zoom == 0 {
            return;
        }
        let p = self.cursor_at();
        let r = self.region();
        let inside = p[0] >= r[0] + r[2] * 0.15
            && p[0] <= r[0] + r[2] * 0.85
            && p[1] >= r[1] + r[3] * 0.15
            && p[1] <= r[1] + r[3] * 0.85;
        if !inside {
            self.zoom_center = p;
        }
    }

    pub fn orbit(&mut self, dyaw: f64, dpitch: f64) {
        self.camera.yaw_deg = (self.camera.yaw_deg + dyaw).rem_euclid(360.0);
        self.camera.pitch_deg = (self.camera.pitch_deg + dpitch).clamp(-90.0, 90.0);
        self.status = format!(
            "3D view: yaw {:.0}°, pitch {:.0}°",
            self.camera.yaw_deg, self.camera.pitch_deg
        );
    }

    pub fn orbit_reset(&mut self) {
        self.camera = OrbitCamera::default();
        self.status = "3D view: the drawing's camera".into();
    }

    // ----- panels -----

    pub fn next_panel(&mut self) {
        self.panel = match self.panel {
            Panel::Joints => Panel::Scales,
            Panel::Scales => Panel::Root,
            Panel::Root => Panel::Joints,
        };
    }

    pub fn panel_move(&mut self, d: i64) {
        match self.panel {
            Panel::Joints => self.select_joint_step(d),
            Panel::Scales => {
                let n = self.session().skeleton.segments.len() as i64 + 1;
                self.scale_row = (self.scale_row as i64 + d).rem_euclid(n) as usize;
            }
            Panel::Root => {
                let n = self.session().file.root_depth.len() as i64;
                if n > 0 {
                    self.root_row = (self.root_row as i64 + d).rem_euclid(n) as usize;
                }
            }
        }
    }

    /// The estimated and effective factor of a segment (row 0 is the global pixels per unit).
    pub fn scale_values(&self, row: usize) -> (Option<f64>, Option<f64>, Option<f64>) {
        let s = self.session();
        let est = self.solved.as_ref().map(|x| &x.estimate);
        if row == 0 {
            let e = est.and_then(|e| e.pixels_per_unit);
            return (
                e,
                s.file.scale.pixels_per_unit,
                s.file.scale.pixels_per_unit.or(e),
            );
        }
        let seg = &s.skeleton.segments[row - 1];
        let e = est.and_then(|e| e.segments.get(row - 1).copied());
        let u = s.file.scale.segments.get(&seg.name).and_then(|x| x.user);
        (e, u, u.or(e))
    }

    pub fn panel_value(&mut self, steps: f64) {
        match self.panel {
            Panel::Joints => {
                self.panel = Panel::Scales;
                self.status = "segment scales: [ ] choose, - + change, e resets".into();
            }
            Panel::Scales => {
                let row = self.scale_row;
                let (_, _, eff) = self.scale_values(row);
                if row == 0 {
                    let Some(v) = eff else {
                        self.status = "no scale yet: place some joints".into();
                        return;
                    };
                    let new = (v * (1.0 + 0.01 * steps)).max(1e-6);
                    let e = self.session().file.edit_global_scale(Some(round6(new)));
                    if self.apply(e) {
                        self.status = format!("global scale {new:.3} px/unit");
                    }
                } else {
                    let v = eff.unwrap_or(1.0);
                    let new = round6((v + 0.01 * steps).max(0.05));
                    let name = self.session().skeleton.segments[row - 1].name.clone();
                    let e = self.session().file.edit_segment_scale(&name, Some(new));
                    if self.apply(e) {
                        self.status = format!("segment {name}: x{new:.2}");
                    }
                }
            }
            Panel::Root => self.root_param(steps),
        }
    }

    pub fn panel_reset(&mut self) {
        match self.panel {
            Panel::Joints => {
                self.status = "e resets a scale or a root range (p shows the panels)".into()
            }
            Panel::Scales => {
                let row = self.scale_row;
                let e = if row == 0 {
                    self.session().file.edit_global_scale(None)
                } else {
                    let name = self.session().skeleton.segments[row - 1].name.clone();
                    self.session().file.edit_segment_scale(&name, None)
                };
                if self.apply(e) {
                    self.status = "back to the estimate".into();
                }
            }
            Panel::Root => {
                let mut ranges = self.session().file.root_depth.clone();
                if self.root_row < ranges.len() {
                    ranges.remove(self.root_row);
                    let e = self.session().file.edit_root_depth(ranges);
                    if self.apply(e) {
                        self.status = "root range removed".into();
                        self.root_row = self.root_row.saturating_sub(1);
                    }
                }
            }
        }
    }

    pub fn toggle_mark(&mut self) {
        if self.mark == Some(self.frame) {
            self.mark = None;
            self.status = "range mark cleared".into();
        } else {
            self.mark = Some(self.frame);
            self.status = format!(
                "range starts at frame {} (go to its end, then r)",
                self.frame
            );
        }
    }

    /// The marked range (or this frame).
    pub fn range(&self) -> (usize, usize) {
        let m = self.mark.unwrap_or(self.frame);
        (m.min(self.frame), m.max(self.frame))
    }

    pub fn root_strategy(&mut self) {
        self.panel = Panel::Root;
        let (start, end) = self.range();
        let mut ranges = self.session().file.root_depth.clone();
        let span = self.session().skeleton.rest_span().max(1e-6);
        let contact = self
            .session()
            .skeleton
            .contacts
            .first()
            .map(|&j| self.session().skeleton.name(j).to_string());
        let z_now = self
            .solved
            .as_ref()
            .and_then(|s| s.solution.root_z.get(self.frame).copied())
            .unwrap_or(0.0);
        let i = match ranges.iter().position(|r| r.start == start && r.end == end) {
            Some(i) => {
                let next = match &ranges[i].strategy {
                    RootStrategy::Manual { .. } => match contact {
                        Some(joint) => RootStrategy::Contact { joint },
                        None => RootStrategy::Velocity,
                    },
                    RootStrategy::Contact { .. } => RootStrategy::Velocity,
                    RootStrategy::Velocity => RootStrategy::Scale {
                        distance: round6(10.0 * span),
                    },
                    RootStrategy::Scale { .. } => RootStrategy::Manual { z: round6(z_now) },
                };
                ranges[i].strategy = next;
                i
            }
            None => {
                ranges.push(RootRange {
                    start,
                    end,
                    strategy: RootStrategy::Manual { z: round6(z_now) },
                });
                ranges.len() - 1
            }
        };
        self.root_row = i;
        let desc = describe_strategy(&ranges[i].strategy);
        let e = self.session().file.edit_root_depth(ranges);
        if self.apply(e) {
            self.status = format!("frames {start}-{end}: root depth {desc} (r again cycles)");
        }
    }

    fn root_param(&mut self, steps: f64) {
        let mut ranges = self.session().file.root_depth.clone();
        let Some(r) = ranges.get_mut(self.root_row) else {
            self.status = "no root range: m marks a start, r sets one".into();
            return;
        };
        let span = self.session().skeleton.rest_span().max(1e-6);
        let sk = &self.session().skeleton;
        match &mut r.strategy {
            RootStrategy::Manual { z } => *z = round6(*z + 0.01 * span * steps),
            RootStrategy::Scale { distance } => {
                *distance = round6((*distance + 0.01 * span * steps).max(1e-3))
            }
            RootStrategy::Contact { joint } => {
                let c = &sk.contacts;
                if !c.is_empty() {
                    let i = c.iter().position(|&j| sk.name(j) == joint).unwrap_or(0) as i64;
                    let k = (i + steps.signum() as i64).rem_euclid(c.len() as i64) as usize;
                    *joint = sk.name(c[k]).to_string();
                }
            }
            RootStrategy::Velocity => {
                self.status = "velocity has no parameter".into();
                return;
            }
        }
        let desc = describe_strategy(&r.strategy);
        let e = self.session().file.edit_root_depth(ranges);
        if self.apply(e) {
            self.status = format!("root depth {desc}");
        }
    }
}

pub fn describe_strategy(s: &RootStrategy) -> String {
    match s {
        RootStrategy::Manual { z } => format!("manual z {z:.3}"),
        RootStrategy::Contact { joint } => format!("contact {joint}"),
        RootStrategy::Velocity => "velocity".into(),
        RootStrategy::Scale { distance } => format!("scale, distance {distance:.3}"),
    }
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The canvas of a session with no pictures: 1920x1080, or larger to hold every mark.
fn blank_canvas(s: &crate::session::Session) -> (u32, u32) {
    let (mut w, mut h) = (1920.0f64, 1080.0f64);
    for fa in s.file.frames.values() {
        for m in fa.joints.values() {
            if let Some([u, v]) = m.at {
                w = w.max(u * 1.05);
                h = h.max(v * 1.05);
            }
        }
    }
    (w.min(1e6) as u32, h.min(1e6) as u32)
}

/// A bit in words, for the status line.
fn bit_words(d: Depth) -> &'static str {
    match d {
        Depth::Near => "near (in front of its parent, toward the viewer)",
        Depth::Far => "far (behind its parent, away from the viewer)",
    }
}
