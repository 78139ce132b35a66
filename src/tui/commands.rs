//! The command table: every command the UI offers, with its name (the key file uses it), a doc
//! line, its default keys and its function. The keymap, the `?` help and `docs/keymap.md` are all
//! generated from this one table.

use super::app::{App, Panel};

/// One command.
pub struct Command {
    pub name: &'static str,
    /// The help's section.
    pub group: &'static str,
    pub doc: &'static str,
    pub keys: &'static [&'static str],
    pub run: fn(&mut App),
}

/// A command, by its index in [`COMMANDS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CommandId(pub usize);

impl CommandId {
    pub fn by_name(name: &str) -> Option<CommandId> {
        COMMANDS.iter().position(|c| c.name == name).map(CommandId)
    }

    pub fn command(self) -> &'static Command {
        &COMMANDS[self.0]
    }
}

const FRAMES: &str = "Frames and timeline";
const JOINTS: &str = "Joints";
const VIEW: &str = "View";
const PANELS: &str = "Panels: segment scales and root depth";
const GENERAL: &str = "General";

pub static COMMANDS: &[Command] = &[
    // Frames.
    Command {
        name: "next_frame",
        group: FRAMES,
        doc: "next frame",
        keys: &[".", "pagedown"],
        run: |a| a.step_frame(1),
    },
    Command {
        name: "prev_frame",
        group: FRAMES,
        doc: "previous frame",
        keys: &[",", "pageup"],
        run: |a| a.step_frame(-1),
    },
    Command {
        name: "next_key",
        group: FRAMES,
        doc: "next key frame",
        keys: &[">"],
        run: |a| a.jump_key(true),
    },
    Command {
        name: "prev_key",
        group: FRAMES,
        doc: "previous key frame",
        keys: &["<"],
        run: |a| a.jump_key(false),
    },
    Command {
        name: "next_problem",
        group: FRAMES,
        doc: "next frame with a problem (clamped bone, missing joint)",
        keys: &["n"],
        run: |a| a.jump_problem(true),
    },
    Command {
        name: "prev_problem",
        group: FRAMES,
        doc: "previous frame with a problem",
        keys: &["N"],
        run: |a| a.jump_problem(false),
    },
    Command {
        name: "first_frame",
        group: FRAMES,
        doc: "first frame",
        keys: &["home"],
        run: |a| a.goto_frame(0),
    },
    Command {
        name: "last_frame",
        group: FRAMES,
        doc: "last frame",
        keys: &["end"],
        run: |a| a.goto_frame(usize::MAX),
    },
    Command {
        name: "play",
        group: FRAMES,
        doc: "play / pause at the shot's frame rate",
        keys: &["space"],
        run: App::toggle_play,
    },
    Command {
        name: "toggle_key",
        group: FRAMES,
        doc: "mark / unmark this frame as a key frame",
        keys: &["k"],
        run: App::toggle_key,
    },
    Command {
        name: "copy_prev_frame",
        group: FRAMES,
        doc: "copy the previous frame's joints onto this frame",
        keys: &["c"],
        run: |a| a.copy_from(false),
    },
    Command {
        name: "copy_prev_key",
        group: FRAMES,
        doc: "copy the previous key frame's joints onto this frame",
        keys: &["C"],
        run: |a| a.copy_from(true),
    },
    // Joints.
    Command {
        name: "next_joint",
        group: JOINTS,
        doc: "select the next joint (click order)",
        keys: &["tab"],
        run: |a| a.select_joint_step(1),
    },
    Command {
        name: "prev_joint",
        group: JOINTS,
        doc: "select the previous joint",
        keys: &["backtab"],
        run: |a| a.select_joint_step(-1),
    },
    Command {
        name: "place_joint",
        group: JOINTS,
        doc: "place the joint at the cursor, go to the next to place",
        keys: &["enter"],
        run: App::place,
    },
    Command {
        name: "nudge_left",
        group: JOINTS,
        doc: "move the joint (or cursor) 1 px left; finer when zoomed",
        keys: &["left"],
        run: |a| a.nudge(-1.0, 0.0),
    },
    Command {
        name: "nudge_right",
        group: JOINTS,
        doc: "move one pixel right",
        keys: &["right"],
        run: |a| a.nudge(1.0, 0.0),
    },
    Command {
        name: "nudge_up",
        group: JOINTS,
        doc: "move one pixel up",
        keys: &["up"],
        run: |a| a.nudge(0.0, -1.0),
    },
    Command {
        name: "nudge_down",
        group: JOINTS,
        doc: "move one pixel down",
        keys: &["down"],
        run: |a| a.nudge(0.0, 1.0),
    },
    Command {
        name: "nudge_left_10",
        group: JOINTS,
        doc: "move ten pixels left",
        keys: &["shift-left"],
        run: |a| a.nudge(-10.0, 0.0),
    },
    Command {
        name: "nudge_right_10",
        group: JOINTS,
        doc: "move ten pixels right",
        keys: &["shift-right"],
        run: |a| a.nudge(10.0, 0.0),
    },
    Command {
        name: "nudge_up_10",
        group: JOINTS,
        doc: "move ten pixels up",
        keys: &["shift-up"],
        run: |a| a.nudge(0.0, -10.0),
    },
    Command {
        name: "nudge_down_10",
        group: JOINTS,
        doc: "move ten pixels down",
        keys: &["shift-down"],
        run: |a| a.nudge(0.0, 10.0),
    },
    Command {
        name: "flip_bit",
        group: JOINTS,
        doc: "flip the joint's near/far bit (near: toward the viewer)",
        keys: &["f"],
        run: App::flip_bit,
    },
    Command {
        name: "keep_bit",
        group: JOINTS,
        doc: "keep the joint's proposed near/far bit as yours",
        keys: &["y"],
        run: App::keep_bit,
    },
    Command {
        name: "ask_bit",
        group: JOINTS,
        doc: "ask: go to the proposed bit the solve is least sure of",
        keys: &["b"],
        run: App::ask_bit,
    },
    Command {
        name: "toggle_occluded",
        group: JOINTS,
        doc: "mark / unmark the selected joint occluded",
        keys: &["o"],
        run: App::toggle_occluded,
    },
    Command {
        name: "delete_joint",
        group: JOINTS,
        doc: "remove the selected joint's mark on this frame",
        keys: &["x", "delete"],
        run: App::delete_joint,
    },
    // View.
    Command {
        name: "zoom_in",
        group: VIEW,
        doc: "zoom in: a magnifier around the selected joint",
        keys: &["z"],
        run: |a| a.zoom_by(true),
    },
    Command {
        name: "zoom_out",
        group: VIEW,
        doc: "zoom out",
        keys: &["Z"],
        run: |a| a.zoom_by(false),
    },
    Command {
        name: "pan_left",
        group: VIEW,
        doc: "pan the zoomed picture left",
        keys: &["H"],
        run: |a| a.pan_by(-1.0, 0.0),
    },
    Command {
        name: "pan_down",
        group: VIEW,
        doc: "pan down",
        keys: &["J"],
        run: |a| a.pan_by(0.0, 1.0),
    },
    Command {
        name: "pan_up",
        group: VIEW,
        doc: "pan up",
        keys: &["K"],
        run: |a| a.pan_by(0.0, -1.0),
    },
    Command {
        name: "pan_right",
        group: VIEW,
        doc: "pan right",
        keys: &["L"],
        run: |a| a.pan_by(1.0, 0.0),
    },
    Command {
        name: "orbit_left",
        group: VIEW,
        doc: "3D preview: turn the figure left",
        keys: &["a"],
        run: |a| a.orbit(-15.0, 0.0),
    },
    Command {
        name: "orbit_right",
        group: VIEW,
        doc: "3D preview: turn the figure right",
        keys: &["d"],
        run: |a| a.orbit(15.0, 0.0),
    },
    Command {
        name: "orbit_up",
        group: VIEW,
        doc: "3D preview: look from higher",
        keys: &["w"],
        run: |a| a.orbit(0.0, 15.0),
    },
    Command {
        name: "orbit_down",
        group: VIEW,
        doc: "3D preview: look from lower",
        keys: &["s"],
        run: |a| a.orbit(0.0, -15.0),
    },
    Command {
        name: "orbit_reset",
        group: VIEW,
        doc: "3D preview: back to the drawing's camera",
        keys: &["v"],
        run: App::orbit_reset,
    },
    // Panels.
    Command {
        name: "next_panel",
        group: PANELS,
        doc: "side panel: joints, segment scales, root depth",
        keys: &["p"],
        run: App::next_panel,
    },
    Command {
        name: "panel_up",
        group: PANELS,
        doc: "select the previous row of the panel",
        keys: &["["],
        run: |a| a.panel_move(-1),
    },
    Command {
        name: "panel_down",
        group: PANELS,
        doc: "select the next row of the panel",
        keys: &["]"],
        run: |a| a.panel_move(1),
    },
    Command {
        name: "value_down",
        group: PANELS,
        doc: "scale smaller; root: less z or distance, prev. contact",
        keys: &["-"],
        run: |a| a.panel_value(-1.0),
    },
    Command {
        name: "value_up",
        group: PANELS,
        doc: "scale larger; root: more z or distance, next contact",
        keys: &["+", "="],
        run: |a| a.panel_value(1.0),
    },
    Command {
        name: "value_down_big",
        group: PANELS,
        doc: "the same by a large step (ten times)",
        keys: &["{"],
        run: |a| a.panel_value(-10.0),
    },
    Command {
        name: "value_up_big",
        group: PANELS,
        doc: "the same by a large step (ten times)",
        keys: &["}"],
        run: |a| a.panel_value(10.0),
    },
    Command {
        name: "value_reset",
        group: PANELS,
        doc: "scale back to the estimate; root: remove the range",
        keys: &["e"],
        run: App::panel_reset,
    },
    Command {
        name: "mark_range",
        group: PANELS,
        doc: "mark this frame as a range start (again: clear it)",
        keys: &["m"],
        run: App::toggle_mark,
    },
    Command {
        name: "root_strategy",
        group: PANELS,
        doc: "root depth of the marked range: manual/contact/velocity/scale",
        keys: &["r"],
        run: App::root_strategy,
    },
    Command {
        name: "show_scales",
        group: PANELS,
        doc: "show the segment scales panel",
        keys: &["S"],
        run: |a| a.panel = Panel::Scales,
    },
    // General.
    Command {
        name: "undo",
        group: GENERAL,
        doc: "undo the last edit",
        keys: &["u", "ctrl-z"],
        run: App::undo,
    },
    Command {
        name: "redo",
        group: GENERAL,
        doc: "redo",
        keys: &["U", "ctrl-r", "ctrl-y"],
        run: App::redo,
    },
    Command {
        name: "save",
        group: GENERAL,
        doc: "save now (every edit is already safe in the journal)",
        keys: &["ctrl-s"],
        run: App::save,
    },
    Command {
        name: "help",
        group: GENERAL,
        doc: "show / hide this help",
        keys: &["?", "f1"],
        run: App::toggle_help,
    },
    Command {
        name: "quit",
        group: GENERAL,
        doc: "save and quit",
        keys: &["q", "ctrl-c"],
        run: App::quit,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_snake_case() {
        let mut seen = std::collections::HashSet::new();
        for c in COMMANDS {
            assert!(seen.insert(c.name), "{} twice", c.name);
            assert!(
                c.name
                    .chars()
                    .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_'),
                "{}",
                c.name
            );
            assert!(!c.doc.is_empty());
        }
    }
}
