//! Drawing: reads the application state, writes cells. No maths beyond placing things on the
//! grid: projections come from `celcap::solve::OrbitCamera`.

use ratatui::buffer::{Buffer, Cell, CellDiffOption};
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as CLine};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Widget};
use ratatui::Frame;
use ratatui_image::picker::ProtocolType;

use super::app::{describe_strategy, App, Panel, ZOOMS};
use super::commands::COMMANDS;
use super::images::{Encoder, Images, KITTY_DIACRITICS, KITTY_PLACEHOLDER};
use crate::session::BitSource;
use crate::solve::Depth;

/// What drawing needs besides the state: the picture cache and the terminal encoder, and what
/// the last frame left over a graphics-protocol picture.
pub struct Painter {
    pub images: Images,
    pub encoder: Encoder,
    /// Where this frame's picture went, how it is sent, which encoding it is.
    picture: Option<(Rect, ProtocolType, u64)>,
    /// Sixel and iTerm2: the picture's rectangle and the cells over it written last frame.
    covered: Option<(Rect, Vec<(u16, u16)>)>,
    /// Flipped to make the terminal be sent a sixel or iTerm2 picture again.
    resend: bool,
    /// What the last frame's sixel or iTerm2 picture cell held (encoding, place, `resend`), when
    /// it was intact: the terminal is sent the picture when this changes.
    sent: Option<(u64, Rect, bool)>,
}

impl Painter {
    pub fn new(images: Images, encoder: Encoder) -> Painter {
        Painter {
            images,
            encoder,
            picture: None,
            covered: None,
            resend: false,
            sent: None,
        }
    }
}

const BONE: Color = Color::Rgb(60, 200, 90);
const BONE_SEL: Color = Color::Rgb(255, 210, 0);
const BONE_BAD: Color = Color::Rgb(235, 40, 40);
const NEAR: Color = Color::Rgb(0, 190, 255);
const FAR: Color = Color::Rgb(220, 60, 220);
const PROPOSED: Color = Color::Rgb(150, 150, 150);
const SELECTED: Color = Color::Rgb(255, 210, 0);
const DIM: Color = Color::Rgb(120, 120, 120);

pub fn draw(f: &mut Frame, app: &App, painter: &mut Painter) {
    let g = app.geometry();
    let full = f.area();
    let buf = f.buffer_mut();
    draw_frame_view(buf, app, painter, g.frame_outer, g.frame);
    draw_panel(buf, app, g.panel);
    draw_preview(buf, app, g.preview);
    draw_timeline(buf, app, g.timeline);
    draw_status(buf, app, g.status);
    if let Some(scroll) = app.help {
        draw_help(buf, app, full, scroll);
    }
    settle_picture(buf, painter);
}

fn set(buf: &mut Buffer, x: u16, y: u16, sym: &str, style: Style) {
    put(buf, x, y, sym, |c| {
        c.set_style(style);
    });
}

/// Writes a symbol over whatever is in a cell, a graphics-protocol picture included, so that it
/// shows (the markers over kitty, sixel and iTerm2 pictures):
/// - kitty pictures are cells of placeholder characters: the symbol replaces the placeholder
///   (that cell shows the symbol instead of the picture); the first cell can also carry the
///   picture's transmission, which is kept in front. [`settle_picture`] then repairs the
///   placeholders after it.
/// - sixel and iTerm2 pictures are one escape sequence in their top-left cell, the cells under the
///   picture marked to be skipped by the screen diff (so a symbol put there would never reach the
///   terminal): the cell is diffed as usual instead ([`settle_picture`] has it written again
///   after the picture in a frame that sends the picture again). The top-left cell (the
///   picture's data) and the one right of it (written straight after the picture, without moving
///   the cursor, which the picture left elsewhere) are left to the picture.
fn put(buf: &mut Buffer, x: u16, y: u16, sym: &str, style: impl FnOnce(&mut Cell)) {
    let left_is_anchor =
        x > buf.area.x && buf.cell((x - 1, y)).is_some_and(|c| is_anchor(c.symbol()));
    let Some(c) = buf.cell_mut((x, y)) else {
        return;
    };
    let old = c.symbol();
    if is_anchor(old) || left_is_anchor {
        return;
    }
    match kitty_transmission(old) {
        Some(keep) => {
            let mut keep = keep.to_string();
            keep.push_str(sym);
            c.set_symbol(&keep);
        }
        None => {
            c.set_symbol(sym);
        }
    }
    if c.diff_option == CellDiffOption::Skip {
        c.set_diff_option(CellDiffOption::None);
    }
    style(c);
}

/// The cell holding a sixel or iTerm2 picture (escape sequences that are not kitty's).
fn is_anchor(sym: &str) -> bool {
    sym.starts_with('\x1b') && !sym.contains(KITTY_PLACEHOLDER) && !sym.contains(KITTY_APC)
}

/// The start of a kitty graphics command (also inside tmux's passthrough).
const KITTY_APC: &str = "\x1b_G";

/// The kitty transmission a cell carries in front of what it shows (up to its last string
/// terminator), if any.
fn kitty_transmission(sym: &str) -> Option<&str> {
    if !sym.contains(KITTY_APC) {
        return None;
    }
    sym.rfind("\x1b\\").map(|i| &sym[..i + 2])
}

/// After everything is drawn, keeps a graphics-protocol picture whole under what was drawn over
/// it:
/// - kitty: a placeholder without diacritics takes its row and column from the placeholder to its
///   left; where that one was drawn over, the chain is broken and the terminal would show the
///   rest of the row from the picture's corner. Those get their row, column (and the id's high
///   byte) spelled out.
/// - sixel and iTerm2: text written over the picture replaces it there; the terminal only gets
///   the picture again when its escape sequence changes. When a cell written over the picture
///   last frame is not written this frame (a marker moved on, the help closed), the picture is
///   sent again (its top-left cell's colour flips, which the diff sees and the picture does not
///   use); in a frame that sends the picture, everything over it is written again after it.
fn settle_picture(buf: &mut Buffer, painter: &mut Painter) {
    let Some((rect, kind, serial)) = painter.picture.take() else {
        painter.covered = None;
        painter.sent = None;
        return;
    };
    let rect = rect.intersection(buf.area);
    match kind {
        ProtocolType::Kitty => repair_kitty_rows(buf, rect),
        ProtocolType::Sixel | ProtocolType::Iterm2 => {
            let mut covered = Vec::new();
            for y in rect.top()..rect.bottom() {
                for x in rect.left()..rect.right() {
                    if (x, y) != (rect.x, rect.y)
                        && buf
                            .cell((x, y))
                            .is_some_and(|c| c.diff_option != CellDiffOption::Skip)
                    {
                        covered.push((x, y));
                    }
                }
            }
            covered.sort_unstable();
            if let Some((r0, before)) = &painter.covered {
                if *r0 == rect && before.iter().any(|p| covered.binary_search(p).is_err()) {
                    painter.resend = !painter.resend;
                }
            }
            let mut sent = None;
            if let Some(c) = buf.cell_mut((rect.x, rect.y)) {
                if is_anchor(c.symbol()) {
                    c.set_fg(if painter.resend {
                        Color::Rgb(0, 0, 1)
                    } else {
                        Color::Reset
                    });
                    sent = Some((serial, rect, painter.resend));
                }
            }
            // The picture goes out this frame (it erases its area first): what is over it is
            // written again after it.
            if sent.is_some() && sent != painter.sent {
                for &p in &covered {
                    if let Some(c) = buf.cell_mut(p) {
                        c.set_diff_option(CellDiffOption::AlwaysUpdate);
                    }
                }
            }
            painter.sent = sent;
            painter.covered = Some((rect, covered));
        }
        ProtocolType::Halfblocks => {
            painter.covered = None;
            painter.sent = None;
        }
    }
}

/// Spells out the position of each kitty placeholder whose left neighbour no longer leads to it.
fn repair_kitty_rows(buf: &mut Buffer, rect: Rect) {
    // The id's high byte, the third diacritic of a row's first placeholder.
    let mut id_extra = None;
    'find: for y in rect.top()..rect.bottom() {
        for x in rect.left()..rect.right() {
            let sym = buf.cell((x, y)).map(|c| c.symbol()).unwrap_or("");
            if let Some(i) = sym.find(KITTY_PLACEHOLDER) {
                if let Some(d) = sym[i..].chars().nth(3) {
                    id_extra = Some(d);
                    break 'find;
                }
            }
        }
    }
    let Some(id_extra) = id_extra else { return };
    for y in rect.top()..rect.bottom() {
        let mut prev_fg: Option<Color> = None;
        for x in rect.left()..rect.right() {
            let Some(c) = buf.cell_mut((x, y)) else {
                continue;
            };
            let sym = c.symbol();
            let Some(i) = sym.find(KITTY_PLACEHOLDER) else {
                prev_fg = None;
                continue;
            };
            let bare = sym[i..].chars().count() == 1;
            if bare && prev_fg != Some(c.fg) {
                let (row, col) = ((y - rect.y) as usize, (x - rect.x) as usize);
                if let (Some(&r), Some(&k)) = (KITTY_DIACRITICS.get(row), KITTY_DIACRITICS.get(col))
                {
                    let mut full = sym[..i].to_string();
                    full.push(KITTY_PLACEHOLDER);
                    full.push(r);
                    full.push(k);
                    full.push(id_extra);
                    c.set_symbol(&full);
                }
            }
            prev_fg = Some(c.fg);
        }
    }
}

fn draw_frame_view(buf: &mut Buffer, app: &App, painter: &mut Painter, outer: Rect, inner: Rect) {
    if outer.width == 0 || outer.height == 0 {
        return;
    }
    let s = app.session();
    let key = if s.file.is_key(app.frame) { " key" } else { "" };
    let zoom = ZOOMS[app.zoom.min(ZOOMS.len() - 1)];
    let title = format!(
        " frame {}/{}{key}{} ",
        app.frame,
        app.frame_count().saturating_sub(1),
        if zoom > 1.0 {
            format!(" · zoom x{zoom}")
        } else {
            String::new()
        }
    );
    if inner != outer {
        Block::default()
            .borders(Borders::ALL)
            .border_style(Style::default().fg(DIM))
            .title(title)
            .render(outer, buf);
    }
    let vp = app.viewport();
    if vp.cells.width == 0 || vp.cells.height == 0 {
        return;
    }
    // The picture, or a blank canvas.
    let mut drawn = false;
    if let Some(path) = app.store.frame_image(app.frame) {
        // Prefetch: this frame, then its neighbours.
        let n = app.frame_count();
        let mut want = vec![path.clone()];
        for d in [1i64, -1, 2, -2, 3, 4] {
            let f = app.frame as i64 + d;
            if f >= 0 && (f as usize) < n {
                if let Some(p) = app.store.frame_image(f as usize) {
                    if !want.contains(&p) {
                        want.push(p);
                    }
                }
            }
        }
        painter.images.want(want);
        match painter.images.get(&path) {
            Some(img) => {
                if let Some(p) =
                    painter
                        .encoder
                        .encode(&path, &img, vp.region, vp.cells.width, vp.cells.height)
                {
                    let size = p.size();
                    ratatui_image::Image::new(p)
                        .allow_clipping(true)
                        .render(vp.cells, buf);
                    let r = Rect::new(
                        vp.cells.x,
                        vp.cells.y,
                        size.width.min(vp.cells.width),
                        size.height.min(vp.cells.height),
                    );
                    painter.picture = Some((
                        r,
                        painter.encoder.picker.protocol_type(),
                        painter.encoder.last_serial(),
                    ));
                    drawn = true;
                }
            }
            None => {
                let msg = match painter.images.error(&path) {
                    Some(e) => format!("cannot read the picture: {e}"),
                    None => "loading…".to_string(),
                };
                Paragraph::new(msg)
                    .style(Style::default().fg(DIM))
                    .render(vp.cells, buf);
                drawn = true;
            }
        }
    }
    if !drawn {
        buf.set_style(vp.cells, Style::default().bg(Color::Rgb(28, 28, 32)));
    }
    draw_overlay(buf, app, vp);
}

/// Bones (braille lines) and joint markers over the picture.
fn draw_overlay(buf: &mut Buffer, app: &App, vp: super::app::Viewport) {
    let s = app.session();
    let sk = &s.skeleton;
    let r = vp.region;
    let clamped: Vec<usize> = app.frame_clamps().iter().map(|c| c.joint).collect();
    let mut lines = Vec::new();
    for j in sk.bones() {
        let Some(p) = sk.parent(j) else { continue };
        if let (Some(a), Some(b)) = (app.joint_at(p), app.joint_at(j)) {
            let color = if clamped.contains(&j) {
                BONE_BAD
            } else if j == app.joint {
                BONE_SEL
            } else {
                BONE
            };
            lines.push((a, b, color));
        }
    }
    if !lines.is_empty() {
        // Canvas y grows upward: flip v.
        let canvas = Canvas::default()
            .marker(Marker::Braille)
            .x_bounds([r[0], r[0] + r[2]])
            .y_bounds([-(r[1] + r[3]), -r[1]])
            .paint(|ctx| {
                for (a, b, color) in &lines {
                    ctx.draw(&CLine {
                        x1: a[0],
                        y1: -a[1],
                        x2: b[0],
                        y2: -b[1],
                        color: *color,
                    });
                }
            });
        overlay_canvas(buf, vp.cells, &canvas);
    }
    // Joints.
    for j in 0..sk.len() {
        let Some(at) = app.joint_at(j) else { continue };
        let Some((x, y)) = vp.to_cell(at) else {
            continue;
        };
        let mark = app.mark_of(j);
        let occluded = mark.is_some_and(|m| m.occluded);
        let (sym, color) = if sk.parent(j).is_none() {
            ("◆", Color::White)
        } else {
            match app.bit_of(j) {
                Some((Depth::Near, BitSource::User)) => ("●", NEAR),
                Some((Depth::Far, BitSource::User)) => ("○", FAR),
                Some((Depth::Near, BitSource::Proposed)) => ("•", PROPOSED),
                Some((Depth::Far, BitSource::Proposed)) => ("◦", PROPOSED),
                None => ("•", PROPOSED),
            }
        };
        let sym = if occluded { "×" } else { sym };
        let mut style = Style::default().fg(color).add_modifier(Modifier::BOLD);
        if j == app.joint {
            style = Style::default()
                .fg(Color::Black)
                .bg(SELECTED)
                .add_modifier(Modifier::BOLD);
        }
        set(buf, x, y, sym, style);
    }
    // The keyboard cursor for a joint not placed yet.
    if app.joint_at(app.joint).is_none() {
        if let Some((x, y)) = vp.to_cell(app.cursor) {
            set(
                buf,
                x,
                y,
                "+",
                Style::default()
                    .fg(Color::Black)
                    .bg(SELECTED)
                    .add_modifier(Modifier::BOLD),
            );
        }
    }
}

/// Renders a canvas into a scratch buffer and copies only the painted cells (symbol and colour),
/// so what is under it (the picture's colours) stays.
fn overlay_canvas<F: Fn(&mut ratatui::widgets::canvas::Context)>(
    buf: &mut Buffer,
    area: Rect,
    canvas: &Canvas<'_, F>,
) {
    let area = area.intersection(buf.area);
    if area.is_empty() {
        return;
    }
    let mut scratch = Buffer::empty(area);
    canvas.render(area, &mut scratch);
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            let Some(src) = scratch.cell((x, y)) else {
                continue;
            };
            let sym = src.symbol();
            if sym == " " || sym == "\u{2800}" {
                continue;
            }
            let (sym, fg) = (sym.to_string(), src.fg);
            put(buf, x, y, &sym, |c| {
                c.set_fg(fg);
            });
        }
    }
}

fn panel_title(app: &App) -> Line<'static> {
    let tab = |name: &'static str, on: bool| {
        if on {
            Span::styled(
                format!(" {name} "),
                Style::default().fg(Color::Black).bg(SELECTED),
            )
        } else {
            Span::styled(format!(" {name} "), Style::default().fg(DIM))
        }
    };
    Line::from(vec![
        tab("Joints", app.panel == Panel::Joints),
        tab("Scales", app.panel == Panel::Scales),
        tab("Root", app.panel == Panel::Root),
        Span::styled(" p ", Style::default().fg(DIM)),
    ])
}

fn draw_panel(buf: &mut Buffer, app: &App, area: Rect) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let block = Block::default()
        .borders(Borders::ALL)
        .border_style(Style::default().fg(DIM))
        .title(panel_title(app));
    let inner = block.inner(area);
    block.render(area, buf);
    let lines = match app.panel {
        Panel::Joints => joint_lines(app, inner.height as usize),
        Panel::Scales => scale_lines(app),
        Panel::Root => root_lines(app),
    };
    Paragraph::new(lines).render(inner, buf);
}

fn joint_lines(app: &App, height: usize) -> Vec<Line<'static>> {
    let s = app.session();
    let sk = &s.skeleton;
    let order: Vec<usize> = if sk.click_order.len() == sk.len() {
        sk.click_order.clone()
    } else {
        (0..sk.len()).collect()
    };
    let clamps = app.frame_clamps().to_vec();
    let slips = app.frame_slips();
    let unplaced = order.iter().filter(|&&j| app.mark_of(j).is_none()).count();
    let mut out = vec![Line::from(Span::styled(
        if unplaced == 0 {
            "all joints placed".to_string()
        } else {
            format!("{unplaced} not placed yet")
        },
        Style::default().fg(if unplaced == 0 { BONE } else { SELECTED }),
    ))];
    let rows = height.saturating_sub(1).max(1);
    let sel = order.iter().position(|&j| j == app.joint).unwrap_or(0);
    let first = sel
        .saturating_sub(rows / 2)
        .min(order.len().saturating_sub(rows));
    for &j in order.iter().skip(first).take(rows) {
        let m = app.mark_of(j);
        let name = sk.name(j).to_string();
        let pos = match app.joint_at(j) {
            Some([u, v]) => format!("{u:7.1} {v:6.1}"),
            None if m.is_some_and(|m| m.occluded) => format!("{:>14}", "hidden"),
            None => format!("{:>14}", "—"),
        };
        let bit = match app.bit_of(j).filter(|_| m.is_some()) {
            Some((Depth::Near, BitSource::User)) => {
                Span::styled("near ", Style::default().fg(NEAR))
            }
            Some((Depth::Far, BitSource::User)) => Span::styled("far  ", Style::default().fg(FAR)),
            Some((Depth::Near, BitSource::Proposed)) => Span::styled(
                "near?",
                Style::default().fg(PROPOSED).add_modifier(Modifier::ITALIC),
            ),
            Some((Depth::Far, BitSource::Proposed)) => Span::styled(
                "far? ",
                Style::default().fg(PROPOSED).add_modifier(Modifier::ITALIC),
            ),
            None => Span::raw("     "),
        };
        let mut spans = vec![
            Span::styled(
                format!("{} {:<14.14}", if j == app.joint { "▶" } else { " " }, name),
                if j == app.joint {
                    Style::default().fg(SELECTED).add_modifier(Modifier::BOLD)
                } else if m.is_none() {
                    Style::default().fg(DIM)
                } else {
                    Style::default()
                },
            ),
            Span::raw(pos),
            Span::raw(" "),
            bit,
        ];
        if m.is_some_and(|m| m.occluded) {
            spans.push(Span::styled(" occl", Style::default().fg(DIM)));
        }
        if let Some(c) = clamps.iter().find(|c| c.joint == j) {
            spans.push(Span::styled(
                format!(" +{:.0}px", c.excess_px),
                Style::default().fg(BONE_BAD),
            ));
        }
        if slips.contains(&j) {
            spans.push(Span::styled(" slip?", Style::default().fg(BONE_BAD)));
        }
        out.push(Line::from(spans));
    }
    out
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$}"),
        None => "—".into(),
    }
}

fn scale_lines(app: &App) -> Vec<Line<'static>> {
    let s = app.session();
    let sk = &s.skeleton;
    let mut out = vec![Line::from(Span::styled(
        format!(
            "{:<13} {:>8} {:>8} {:>8}",
            "segment", "estimate", "yours", "used"
        ),
        Style::default().fg(DIM),
    ))];
    let clamps = app.frame_clamps().to_vec();
    for row in 0..=sk.segments.len() {
        let (e, u, used) = app.scale_values(row);
        let (name, prec) = if row == 0 {
            ("px/unit".to_string(), 1)
        } else {
            (sk.segments[row - 1].name.clone(), 2)
        };
        let sel = row == app.scale_row;
        let bad = row > 0
            && clamps
                .iter()
                .any(|c| sk.joints[c.joint].segment == Some(row - 1));
        let style = if sel {
            Style::default().fg(SELECTED).add_modifier(Modifier::BOLD)
        } else {
            Style::default()
        };
        let mut spans = vec![Span::styled(
            format!(
                "{}{:<12.12} {:>8} {:>8} {:>8}",
                if sel { "▶" } else { " " },
                name,
                fmt_opt(e, prec),
                fmt_opt(u, prec),
                fmt_opt(used, prec)
            ),
            style,
        )];
        if bad {
            spans.push(Span::styled(" !", Style::default().fg(BONE_BAD)));
        }
        out.push(Line::from(spans));
    }
    out.push(Line::from(Span::styled(
        "[ ] choose  - + step  { } big step  e estimate",
        Style::default().fg(DIM),
    )));
    if clamps.is_empty() {
        out.push(Line::from(Span::styled(
            "no bone drawn too long on this frame",
            Style::default().fg(DIM),
        )));
    } else {
        out.push(Line::from("drawn longer than their 3D length:"));
        for c in &clamps {
            out.push(Line::from(Span::styled(
                format!(
                    "  {:<14} +{:.1}px ({})",
                    sk.name(c.joint),
                    c.excess_px,
                    c.excess_text(0)
                ),
                Style::default().fg(BONE_BAD),
            )));
        }
    }
    out
}

fn root_lines(app: &App) -> Vec<Line<'static>> {
    let s = app.session();
    let z = app
        .solved
        .as_ref()
        .and_then(|x| x.solution.root_z.get(app.frame).copied());
    let plan = s.solve_options().root;
    let (now, _) = plan.at(app.frame);
    let now = match now {
        crate::solve::RootDepth::Manual { z } => format!("manual z {z:.3}"),
        crate::solve::RootDepth::Contact { joint } => {
            format!("contact {}", s.skeleton.name(*joint))
        }
        crate::solve::RootDepth::Velocity => "velocity".into(),
        crate::solve::RootDepth::Scale { distance } => format!("scale, distance {distance:.3}"),
    };
    let (a, b) = app.range();
    let mut out = vec![
        Line::from(format!("frame {}: {now}", app.frame)),
        Line::from(format!("root z here: {}", fmt_opt(z, 3))),
        Line::from(Span::styled(
            match app.mark {
                Some(_) => format!("range {a}-{b} (m clears the mark)"),
                None => format!("range: frame {a} (m marks a start)"),
            },
            Style::default().fg(DIM),
        )),
        Line::from(Span::styled(
            "r strategy  [ ] choose  - + value  e remove",
            Style::default().fg(DIM),
        )),
    ];
    if s.file.root_depth.is_empty() {
        out.push(Line::from("no ranges: manual z = 0 everywhere"));
    }
    for (i, r) in s.file.root_depth.iter().enumerate() {
        let sel = i == app.root_row;
        out.push(Line::from(Span::styled(
            format!(
                "{}{:>5}-{:<5} {}",
                if sel { "▶" } else { " " },
                r.start,
                r.end,
                describe_strategy(&r.strategy)
            ),
            if sel {
                Style::default().fg(SELECTED).add_modifier(Modifier::BOLD)
            } else {
                Style::default()
            },
        )));
    }
    out
}

fn draw_preview(buf: &mut Buffer, app: &App, area: Rect) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let title = format!(
        " 3D  yaw {:.0}° pitch {:.0}°  a d w s ",
        app.camera.yaw_deg, app.camera.pitch_deg
    );
    let block = Block::default()
        .borders(Borders::ALL)
        .border_style(Style::default().fg(DIM))
        .title(title);
    let inner = block.inner(area);
    block.render(area, buf);
    if inner.width == 0 || inner.height == 0 {
        return;
    }
    let s = app.session();
    let sk = &s.skeleton;
    let Some(pose) = app
        .solved
        .as_ref()
        .and_then(|x| x.solution.poses.get(app.frame))
    else {
        Paragraph::new("place joints to see the figure in 3D")
            .style(Style::default().fg(DIM))
            .render(inner, buf);
        return;
    };
    let cam = app.camera;
    let proj: Vec<Option<glam::DVec2>> = pose
        .joints
        .iter()
        .map(|p| p.map(|q| cam.project(q)))
        .collect();
    // Centred on the figure (its projected bounding box), at a size fixed by the skeleton.
    let mut lo = glam::DVec2::splat(f64::INFINITY);
    let mut hi = glam::DVec2::splat(f64::NEG_INFINITY);
    for p in proj.iter().flatten() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let center = (lo + hi) / 2.0;
    if !center.is_finite() {
        Paragraph::new("no joint solved on this frame")
            .style(Style::default().fg(DIM))
            .render(inner, buf);
        return;
    }
    // Square dots: a braille cell is 2 x 4 dots on a cell about 1 x 2 wide.
    let half = (0.6 * sk.rest_span())
        .max(0.55 * (hi - lo).max_element())
        .max(1e-6);
    let aspect = inner.width as f64 / (inner.height as f64 * 2.0);
    let (hx, hy) = if aspect >= 1.0 {
        (half * aspect, half)
    } else {
        (half, half / aspect)
    };
    let clamped: Vec<usize> = pose.clamped.iter().map(|c| c.joint).collect();
    let sel = app.joint;
    let canvas = Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([center.x - hx, center.x + hx])
        .y_bounds([center.y - hy, center.y + hy])
        .paint(|ctx| {
            for j in sk.bones() {
                let Some(p) = sk.parent(j) else { continue };
                if let (Some(a), Some(b)) = (proj[p], proj[j]) {
                    let color = if clamped.contains(&j) {
                        BONE_BAD
                    } else if j == sel {
                        BONE_SEL
                    } else {
                        BONE
                    };
                    ctx.draw(&CLine {
                        x1: a.x,
                        y1: a.y,
                        x2: b.x,
                        y2: b.y,
                        color,
                    });
                }
            }
            // The ground line under the root, for orientation.
            ctx.draw(&CLine {
                x1: center.x - half * 0.5,
                y1: center.y - half * 0.9,
                x2: center.x + half * 0.5,
                y2: center.y - half * 0.9,
                color: DIM,
            });
        });
    canvas.render(inner, buf);
}

fn draw_timeline(buf: &mut Buffer, app: &App, area: Rect) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let s = app.session();
    let n = app.frame_count();
    let w = area.width as usize;
    let bucket = |i: usize| -> (usize, usize) {
        let a = i * n / w;
        let b = ((i + 1) * n / w).max(a + 1).min(n);
        (a, b)
    };
    let cur_col = (app.frame * w / n).min(w - 1);
    let (ra, rb) = app.range();
    // Row 0: the frames.
    for i in 0..w {
        let (a, b) = bucket(i);
        if a >= n {
            break;
        }
        let key = (a..b).any(|f| s.file.is_key(f));
        let prob = (a..b).any(|f| app.problems.get(f).copied().unwrap_or(false));
        let some = (a..b).any(|f| s.file.frames.contains_key(&f));
        let (sym, mut style) = if prob {
            (
                "!",
                Style::default().fg(BONE_BAD).add_modifier(Modifier::BOLD),
            )
        } else if key {
            ("◆", Style::default().fg(SELECTED))
        } else if some {
            ("·", Style::default().fg(Color::White))
        } else {
            ("─", Style::default().fg(DIM))
        };
        if app.mark.is_some() && b > ra && a <= rb {
            style = style.bg(Color::Rgb(40, 40, 90));
        }
        if i == cur_col {
            style = style.add_modifier(Modifier::REVERSED);
        }
        set(buf, area.x + i as u16, area.y, sym, style);
    }
    // Row 1: the root depth over the shot.
    if area.height >= 2 {
        if let Some(z) = app.solved.as_ref().map(|x| &x.solution.root_z) {
            let (lo, hi) = z
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            const BARS: [&str; 8] = ["▁", "▂", "▃", "▄", "▅", "▆", "▇", "█"];
            for i in 0..w {
                let (a, b) = bucket(i);
                if a >= n || a >= z.len() {
                    break;
                }
                let v =
                    z[a..b.min(z.len())].iter().sum::<f64>() / (b.min(z.len()) - a).max(1) as f64;
                let k = if hi - lo > 1e-9 {
                    (((v - lo) / (hi - lo)) * 7.0).round().clamp(0.0, 7.0) as usize
                } else {
                    0
                };
                let mut st = Style::default().fg(Color::Rgb(90, 140, 220));
                if i == cur_col {
                    st = st.add_modifier(Modifier::REVERSED);
                }
                set(buf, area.x + i as u16, area.y + 1, BARS[k], st);
            }
        }
    }
    // Row 2: the legend.
    if area.height >= 3 {
        let z = app
            .solved
            .as_ref()
            .and_then(|x| x.solution.root_z.get(app.frame).copied());
        let text = format!(
            "frame {}/{}  ◆ key  ! problem  ▁▇ root depth (here {})  , . step  < > keys  n problems  space play",
            app.frame,
            n - 1,
            fmt_opt(z, 3)
        );
        Paragraph::new(text)
            .style(Style::default().fg(DIM))
            .render(Rect::new(area.x, area.y + 2, area.width, 1), buf);
    }
}

fn draw_status(buf: &mut Buffer, app: &App, area: Rect) {
    if area.width == 0 || area.height == 0 {
        return;
    }
    let right = format!(
        " {} · {}{} ",
        app.joint_name(),
        if app.store.is_dirty() {
            "journaled"
        } else {
            "saved"
        },
        if app.playing { " · ▶" } else { "" }
    );
    let rw = (right.chars().count() as u16).min(area.width / 2);
    let [l, r] = Layout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Min(0), Constraint::Length(rw)])
        .areas(area);
    Paragraph::new(format!(" {}", app.status))
        .style(Style::default().bg(Color::Rgb(30, 30, 40)).fg(Color::White))
        .render(l, buf);
    Paragraph::new(right)
        .style(Style::default().bg(Color::Rgb(30, 30, 40)).fg(SELECTED))
        .render(r, buf);
}

/// The help lines: every command with its keys, by group.
pub fn help_lines(app: &App) -> Vec<Line<'static>> {
    let mut out = Vec::new();
    let mut group = "";
    for (i, c) in COMMANDS.iter().enumerate() {
        if c.group != group {
            group = c.group;
            if !out.is_empty() {
                out.push(Line::from(""));
            }
            out.push(Line::from(Span::styled(
                group.to_string(),
                Style::default().fg(SELECTED).add_modifier(Modifier::BOLD),
            )));
        }
        let keys = app.keymap.key_names(super::commands::CommandId(i));
        out.push(Line::from(vec![
            Span::styled(format!("  {keys:<16.16} "), Style::default().fg(NEAR)),
            Span::raw(c.doc.to_string()),
        ]));
    }
    out.push(Line::from(""));
    out.push(Line::from(Span::styled(
        "Mouse: a click places the selected joint (or picks one up),",
        Style::default().fg(DIM),
    )));
    out.push(Line::from(Span::styled(
        "  drag moves it, click the timeline to go there, wheel steps frames.",
        Style::default().fg(DIM),
    )));
    out.push(Line::from(Span::styled(
        "Markers: ● near  ○ far (your bits)  • ◦ proposed  × occluded  ◆ root",
        Style::default().fg(DIM),
    )));
    out
}

fn draw_help(buf: &mut Buffer, app: &App, area: Rect, scroll: u16) {
    if area.width < 4 || area.height < 3 {
        return;
    }
    let w = area.width.saturating_sub(2).min(190);
    let h = area.height.saturating_sub(2);
    let r = Rect::new(area.x + (area.width - w) / 2, area.y + 1, w, h);
    Clear.render(r, buf);
    let block = Block::default()
        .borders(Borders::ALL)
        .title(" help: ↑ ↓ scroll, any other key closes ")
        .style(Style::default().bg(Color::Rgb(20, 20, 26)));
    let inner = block.inner(r);
    block.render(r, buf);
    let lines = help_lines(app);
    // Two columns when there is room, split at a section break near the middle.
    let (left, right) = if inner.width >= 150 {
        let mid = lines.len() / 2;
        let split = (mid..lines.len())
            .find(|&i| lines[i].width() == 0)
            .unwrap_or(mid);
        let mut l = lines;
        let r = l.split_off(split.min(l.len()));
        let r: Vec<Line> = r.into_iter().skip_while(|x| x.width() == 0).collect();
        (l, Some(r))
    } else {
        (lines, None)
    };
    let rows = left.len().max(right.as_ref().map_or(0, |r| r.len())) as u16;
    let scroll = scroll.min(rows.saturating_sub(inner.height));
    match right {
        Some(rl) => {
            let [a, b] = Layout::default()
                .direction(Direction::Horizontal)
                .constraints([Constraint::Percentage(50), Constraint::Percentage(50)])
                .areas(inner);
            Paragraph::new(left).scroll((scroll, 0)).render(a, buf);
            Paragraph::new(rl).scroll((scroll, 0)).render(b, buf);
        }
        None => Paragraph::new(left).scroll((scroll, 0)).render(inner, buf),
    }
}
