//! Keys as data: key names (`ctrl-z`, `shift-left`, `?`), a keymap from keys to command names built
//! from the command table's defaults, and the user's YAML file merged over it.
//!
//! The user's file (`$XDG_CONFIG_HOME/celcap/keys.yaml`) maps command names to lists of keys; a
//! command named there gets exactly those keys (an empty list unbinds it), every other command
//! keeps its defaults:
//! ```yaml
//! flip_bit: [b]
//! undo: [u, ctrl-z]
//! ```

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::commands::{CommandId, COMMANDS};
use crate::error::InputError;

/// A key with its modifiers, normalised so that a typed `?` and the name `?` compare equal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Key {
    pub code: KeyCode,
    pub mods: KeyModifiers,
}

impl Key {
    /// From a terminal key event. Shift is dropped for characters (it is in the character).
    pub fn from_event(e: &KeyEvent) -> Key {
        let mut mods =
            e.modifiers & (KeyModifiers::CONTROL | KeyModifiers::ALT | KeyModifiers::SHIFT);
        let code = match e.code {
            KeyCode::Char(c) => {
                mods.remove(KeyModifiers::SHIFT);
                if mods.contains(KeyModifiers::CONTROL) {
                    KeyCode::Char(c.to_ascii_lowercase())
                } else {
                    KeyCode::Char(c)
                }
            }
            KeyCode::BackTab => {
                mods.remove(KeyModifiers::SHIFT);
                KeyCode::BackTab
            }
            c => c,
        };
        Key { code, mods }
    }

    /// Parses a key name: `a`, `A`, `?`, `ctrl-z`, `alt-x`, `shift-left`, `enter`, `f2`.
    pub fn parse(name: &str) -> Result<Key, String> {
        let mut mods = KeyModifiers::NONE;
        let mut rest = name;
        loop {
            let lower = rest.to_ascii_lowercase();
            let (m, n) = if lower.starts_with("ctrl-") && rest.len() > 5 {
                (KeyModifiers::CONTROL, 5)
            } else if lower.starts_with("alt-") && rest.len() > 4 {
                (KeyModifiers::ALT, 4)
            } else if lower.starts_with("shift-") && rest.len() > 6 {
                (KeyModifiers::SHIFT, 6)
            } else {
                break;
            };
            mods |= m;
            rest = &rest[n..];
        }
        let code = match rest.to_ascii_lowercase().as_str() {
            "left" => KeyCode::Left,
            "right" => KeyCode::Right,
            "up" => KeyCode::Up,
            "down" => KeyCode::Down,
            "enter" | "return" => KeyCode::Enter,
            "esc" | "escape" => KeyCode::Esc,
            "tab" => KeyCode::Tab,
            "backtab" => KeyCode::BackTab,
            "space" => KeyCode::Char(' '),
            "backspace" => KeyCode::Backspace,
            "delete" | "del" => KeyCode::Delete,
            "insert" => KeyCode::Insert,
            "home" => KeyCode::Home,
            "end" => KeyCode::End,
            "pageup" => KeyCode::PageUp,
            "pagedown" => KeyCode::PageDown,
            "minus" => KeyCode::Char('-'),
            "plus" => KeyCode::Char('+'),
            l if l.len() > 1 && l.starts_with('f') && l[1..].parse::<u8>().is_ok() => {
                KeyCode::F(l[1..].parse().unwrap_or(1))
            }
            _ => {
                let mut cs = rest.chars();
                match (cs.next(), cs.next()) {
                    (Some(c), None) => KeyCode::Char(c),
                    _ => return Err(format!("'{name}' is not a key name")),
                }
            }
        };
        // Shift with a character is the character itself.
        if let KeyCode::Char(c) = code {
            if mods.contains(KeyModifiers::SHIFT) && !mods.contains(KeyModifiers::CONTROL) {
                mods.remove(KeyModifiers::SHIFT);
                let up: Vec<char> = c.to_uppercase().collect();
                return Ok(Key {
                    code: KeyCode::Char(up[0]),
                    mods,
                });
            }
            if mods.contains(KeyModifiers::CONTROL) {
                return Ok(Key {
                    code: KeyCode::Char(c.to_ascii_lowercase()),
                    mods: mods - KeyModifiers::SHIFT,
                });
            }
        }
        if code == KeyCode::BackTab {
            mods.remove(KeyModifiers::SHIFT);
        }
        Ok(Key { code, mods })
    }

    /// The canonical name (what [`Key::parse`] reads back).
    pub fn name(&self) -> String {
        let mut s = String::new();
        if self.mods.contains(KeyModifiers::CONTROL) {
            s.push_str("ctrl-");
        }
        if self.mods.contains(KeyModifiers::ALT) {
            s.push_str("alt-");
        }
        if self.mods.contains(KeyModifiers::SHIFT) {
            s.push_str("shift-");
        }
        let code = match self.code {
            KeyCode::Left => "left".into(),
            KeyCode::Right => "right".into(),
            KeyCode::Up => "up".into(),
            KeyCode::Down => "down".into(),
            KeyCode::Enter => "enter".into(),
            KeyCode::Esc => "esc".into(),
            KeyCode::Tab => "tab".into(),
            KeyCode::BackTab => "backtab".into(),
            KeyCode::Char(' ') => "space".into(),
            KeyCode::Backspace => "backspace".into(),
            KeyCode::Delete => "delete".into(),
            KeyCode::Insert => "insert".into(),
            KeyCode::Home => "home".into(),
            KeyCode::End => "end".into(),
            KeyCode::PageUp => "pageup".into(),
            KeyCode::PageDown => "pagedown".into(),
            KeyCode::F(n) => format!("f{n}"),
            KeyCode::Char(c) => c.to_string(),
            other => format!("{other:?}").to_ascii_lowercase(),
        };
        s.push_str(&code);
        s
    }
}

/// Keys to commands, and each command's keys (for the help).
#[derive(Debug, Clone)]
pub struct Keymap {
    map: HashMap<Key, CommandId>,
    keys: Vec<Vec<Key>>,
}

impl Keymap {
    /// The embedded defaults from the command table.
    pub fn defaults() -> Keymap {
        let keys: Vec<Vec<Key>> = COMMANDS
            .iter()
            .map(|c| {
                c.keys
                    .iter()
                    .map(|k| Key::parse(k).unwrap_or_else(|e| panic!("command table: {e}")))
                    .collect()
            })
            .collect();
        Keymap::from_keys(keys)
    }

    fn from_keys(keys: Vec<Vec<Key>>) -> Keymap {
        let mut map = HashMap::new();
        for (i, ks) in keys.iter().enumerate() {
            for k in ks {
                map.entry(*k).or_insert(CommandId(i));
            }
        }
        Keymap { map, keys }
    }

    /// The defaults with the user's YAML text merged over them. `origin` names the file in errors.
    pub fn with_overrides(yaml: &str, origin: &str) -> Result<Keymap, InputError> {
        let mut keys = Keymap::defaults().keys;
        if yaml.trim().is_empty() {
            return Ok(Keymap::from_keys(keys));
        }
        let user: BTreeMap<String, Vec<String>> = serde_yaml::from_str(yaml)
            .map_err(|e| InputError::from_yaml(&e).in_file(origin))
            .map_err(|e| InputError {
                message: format!("{} (expected `command_name: [key, ...]`)", e.message),
                ..e
            })?;
        let mut taken: HashMap<Key, String> = HashMap::new();
        for (name, list) in &user {
            let Some(id) = CommandId::by_name(name) else {
                return Err(InputError::new(format!(
                    "unknown command '{name}' (see `celcap keymap` for the names)"
                ))
                .in_file(origin)
                .at(crate::error::line_of(yaml, name), None));
            };
            let mut parsed = Vec::new();
            for k in list {
                let key = Key::parse(k).map_err(|e| {
                    InputError::new(format!("{name}: {e}"))
                        .in_file(origin)
                        .at(crate::error::line_of(yaml, name), None)
                })?;
                if let Some(other) = taken.insert(key, name.clone()) {
                    return Err(InputError::new(format!(
                        "key '{k}' is given to both '{other}' and '{name}'"
                    ))
                    .in_file(origin));
                }
                parsed.push(key);
            }
            keys[id.0] = parsed;
        }
        // A user's key wins over a default binding of another command.
        for (i, ks) in keys.iter_mut().enumerate() {
            let name = COMMANDS[i].name;
            if user.contains_key(name) {
                continue;
            }
            ks.retain(|k| !taken.contains_key(k));
        }
        Ok(Keymap::from_keys(keys))
    }

    /// Loads the user's file if it exists (else the defaults).
    pub fn load(path: Option<&Path>) -> Result<Keymap, crate::Error> {
        let Some(p) = path else {
            return Ok(Keymap::defaults());
        };
        match std::fs::read_to_string(p) {
            Ok(s) => Ok(Keymap::with_overrides(&s, &p.display().to_string())?),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Keymap::defaults()),
            Err(e) => Err(crate::Error::io(p, e)),
        }
    }

    pub fn lookup(&self, key: &Key) -> Option<CommandId> {
        self.map.get(key).copied()
    }

    /// A command's keys, by name.
    pub fn keys_of(&self, id: CommandId) -> &[Key] {
        &self.keys[id.0]
    }

    /// A command's keys as text (`a, ctrl-z`).
    pub fn key_names(&self, id: CommandId) -> String {
        let v: Vec<String> = self.keys_of(id).iter().map(Key::name).collect();
        v.join(", ")
    }

    /// The help as a Markdown table (docs/keymap.md).
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "# Keys of `celcap annotate`\n\n\
             Generated from the command table (`celcap keymap --markdown`); a test checks it is current.\n\
             Change keys in `$XDG_CONFIG_HOME/celcap/keys.yaml` (else `~/.config/celcap/keys.yaml`):\n\
             a command named there gets exactly the keys listed, e.g. `flip_bit: [b]`.\n",
        );
        let mut group = "";
        for (i, c) in COMMANDS.iter().enumerate() {
            if c.group != group {
                group = c.group;
                s.push_str(&format!(
                    "\n## {group}\n\n| Keys | Command | What it does |\n| --- | --- | --- |\n"
                ));
            }
            let keys: Vec<String> = self.keys[i]
                .iter()
                .map(|k| format!("`{}`", k.name().replace('|', "\\|")))
                .collect();
            s.push_str(&format!(
                "| {} | `{}` | {} |\n",
                keys.join(" "),
                c.name,
                c.doc
            ));
        }
        s.push_str(
            "\n## Mouse\n\n\
             | Action | What it does |\n| --- | --- |\n\
             | Click on the picture | places the selected joint there (or picks up the joint under the pointer) |\n\
             | Drag | moves the joint; released, it is one edit |\n\
             | Click on the timeline | goes to that frame |\n\
             | Wheel | previous / next frame |\n",
        );
        s
    }
}

/// The user's key file: `$XDG_CONFIG_HOME/celcap/keys.yaml`, else `~/.config/celcap/keys.yaml`.
pub fn user_keys_path() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("celcap").join("keys.yaml"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_names_read_back() {
        for n in [
            "a",
            "A",
            "?",
            "ctrl-z",
            "shift-left",
            "enter",
            "space",
            "f2",
            "alt-x",
            "backtab",
            "<",
        ] {
            let k = Key::parse(n).unwrap();
            assert_eq!(k.name(), n, "{n}");
        }
        assert_eq!(Key::parse("shift-a").unwrap(), Key::parse("A").unwrap());
        assert!(Key::parse("nokey").is_err());
    }

    #[test]
    fn a_typed_key_matches_its_name() {
        let e = KeyEvent::new(KeyCode::Char('?'), KeyModifiers::SHIFT);
        assert_eq!(Key::from_event(&e), Key::parse("?").unwrap());
        let e = KeyEvent::new(KeyCode::Char('Z'), KeyModifiers::SHIFT);
        assert_eq!(Key::from_event(&e), Key::parse("Z").unwrap());
        let e = KeyEvent::new(KeyCode::BackTab, KeyModifiers::SHIFT);
        assert_eq!(Key::from_event(&e), Key::parse("backtab").unwrap());
    }

    #[test]
    fn user_keys_replace_a_commands_defaults_and_steal_keys() {
        let flip = CommandId::by_name("flip_bit").unwrap();
        let km = Keymap::with_overrides("flip_bit: [b, q]\n", "keys.yaml").unwrap();
        assert_eq!(km.lookup(&Key::parse("b").unwrap()), Some(flip));
        assert_eq!(km.lookup(&Key::parse("q").unwrap()), Some(flip));
        assert_eq!(km.lookup(&Key::parse("f").unwrap()), None);
        let quit = CommandId::by_name("quit").unwrap();
        assert!(!km.keys_of(quit).contains(&Key::parse("q").unwrap()));
    }

    #[test]
    fn bad_key_files_name_the_file_and_the_problem() {
        let e = Keymap::with_overrides("no_such_command: [x]\n", "keys.yaml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("keys.yaml") && s.contains("no_such_command"),
            "{s}"
        );
        let e = Keymap::with_overrides("flip_bit: [notakey]\n", "keys.yaml").unwrap_err();
        assert!(e.to_string().contains("notakey"), "{e}");
        let e = Keymap::with_overrides("flip_bit: b\n", "keys.yaml").unwrap_err();
        assert!(e.to_string().contains("keys.yaml"), "{e}");
    }

    #[test]
    fn default_keys_are_not_shared() {
        let mut seen: HashMap<Key, &str> = HashMap::new();
        for c in COMMANDS {
            for k in c.keys {
                let key = Key::parse(k).unwrap();
                if let Some(o) = seen.insert(key, c.name) {
                    panic!("{k} is bound to {o} and {}", c.name);
                }
            }
        }
    }
}
