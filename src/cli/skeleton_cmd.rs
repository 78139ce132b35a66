//! `celcap skeleton list | show | check`.

use clap::Subcommand;

use crate::error::Result;
use crate::skeleton::{find_plugin, list_plugins, Skeleton};
use crate::solve::{prior, upright};

#[derive(Debug, Subcommand)]
pub enum SkeletonCmd {
    /// List the skeletons that can be named by id (embedded and in the user's config directory).
    List,
    /// Show a skeleton: the tree with bone lengths, segments, rigid triples, contacts.
    Show {
        /// A plugin id or a .yaml/.bvh file.
        skeleton: String,
    },
    /// Check a skeleton file; exit 0 if it is valid, 2 with the problem if not.
    Check {
        /// A .yaml or .bvh file (or a plugin id).
        file: String,
    },
    /// Make a skeleton plugin from an AnimatedDrawings char_cfg.yaml: its joints and topology,
    /// bone lengths from the drawing (pixels), z offsets 0, to be edited.
    FromDrawing {
        /// The char_cfg.yaml.
        char_cfg: std::path::PathBuf,
        /// The plugin's id (default: the drawing's folder name).
        #[arg(long)]
        id: Option<String>,
        /// Output .yaml (stdout if absent).
        #[arg(short, long)]
        output: Option<std::path::PathBuf>,
    },
    /// Write a skeleton (from any source: a BVH file, an id) as an editable YAML plugin.
    Export {
        skeleton: String,
        /// Output file (stdout if absent).
        #[arg(short, long)]
        output: Option<std::path::PathBuf>,
    },
}

pub fn run(cmd: &SkeletonCmd) -> Result<()> {
    match cmd {
        SkeletonCmd::List => {
            for p in list_plugins() {
                match p.skeleton() {
                    Ok(s) => println!(
                        "{:<12} {:>3} joints  {}  ({})",
                        p.id(),
                        s.len(),
                        s.description,
                        p.origin()
                    ),
                    Err(e) => println!("{:<12} INVALID: {e}", p.id()),
                }
            }
            Ok(())
        }
        SkeletonCmd::Show { skeleton } => {
            let s = find_plugin(skeleton)?.skeleton()?;
            print!("{}", describe(&s));
            Ok(())
        }
        SkeletonCmd::Check { file } => {
            let p = find_plugin(file)?;
            let s = p.skeleton()?;
            println!(
                "{}: ok: skeleton '{}', {} joints, {} segments, {} rigid triples",
                p.origin(),
                s.id,
                s.len(),
                s.segments.len(),
                s.all_rigid_triples().len()
            );
            Ok(())
        }
        SkeletonCmd::FromDrawing {
            char_cfg,
            id,
            output,
        } => {
            let src = crate::formats::read_text(char_cfg)?;
            let cfg = crate::formats::char_cfg::parse(&src).map_err(|e| e.in_file(char_cfg))?;
            let id = id.clone().unwrap_or_else(|| {
                char_cfg
                    .canonicalize()
                    .ok()
                    .and_then(|p| {
                        p.parent()
                            .and_then(|d| d.file_name())
                            .map(|n| n.to_string_lossy().into_owned())
                    })
                    .unwrap_or_else(|| "drawing".into())
            });
            let s = cfg.skeleton(&id).map_err(|e| e.in_file(char_cfg))?;
            let text = format!(
                "# Made by `celcap skeleton from-drawing` from {}: bone lengths are the drawing's\n# (pixels), z offsets 0. Edit the offsets' z, segments, contacts to suit the character.\n{}",
                char_cfg.display(),
                crate::skeleton::yaml::to_yaml(&s)
            );
            super::write_output(output.as_deref(), &text)
        }
        SkeletonCmd::Export { skeleton, output } => {
            let s = find_plugin(skeleton)?.skeleton()?;
            super::write_output(output.as_deref(), &crate::skeleton::yaml::to_yaml(&s))
        }
    }
}

/// A human-readable description of a skeleton.
pub fn describe(s: &Skeleton) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "skeleton '{}': {}", s.id, s.description);
    let _ = writeln!(out, "{} joints, span {:.4} units", s.len(), s.rest_span());
    fn walk(s: &Skeleton, j: usize, depth: usize, out: &mut String) {
        let seg = s.joints[j]
            .segment
            .map(|k| format!("  [{}]", s.segments[k].name))
            .unwrap_or_default();
        let len = if s.joints[j].parent.is_some() {
            format!("  {:.4}", s.bone_length(j))
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "  {}{}{}{}",
            "  ".repeat(depth),
            s.joints[j].name,
            len,
            seg
        );
        let kids: Vec<usize> = s.children(j).collect();
        for k in kids {
            walk(s, k, depth + 1, out);
        }
    }
    walk(s, 0, 0, &mut out);
    if !s.segments.is_empty() {
        let _ = writeln!(out, "segments:");
        for seg in &s.segments {
            let names: Vec<&str> = seg.bones.iter().map(|&b| s.name(b)).collect();
            let _ = writeln!(out, "  {}: {}", seg.name, names.join(", "));
        }
    }
    let _ = writeln!(out, "rigid triples:");
    for t in s.all_rigid_triples() {
        let own = if s.rigid_triples.contains(&t) {
            ""
        } else {
            "  (derived)"
        };
        let _ = writeln!(
            out,
            "  {}, {}, {}{own}",
            s.name(t[0]),
            s.name(t[1]),
            s.name(t[2])
        );
    }
    let names = |v: &[usize]| v.iter().map(|&j| s.name(j)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(out, "joint limits: {}", joint_limits(s));
    let _ = writeln!(out, "contacts: {}", names(&s.contacts));
    let pairs: Vec<String> = s
        .mirror_pairs
        .iter()
        .map(|&(a, b)| format!("{}/{}", s.name(a), s.name(b)))
        .collect();
    let _ = writeln!(out, "left/right: {}", pairs.join(", "));
    let _ = writeln!(out, "click order: {}", names(&s.click_order));
    out
}

/// The knees and elbows the near/far inference's priors know of, and where they come from.
fn joint_limits(s: &Skeleton) -> String {
    let standing = upright::upright(s);
    let read = standing.as_ref().unwrap_or(s);
    let hinges = prior::hinges(read);
    if hinges.is_empty() {
        return "none (no knee or elbow declared or found in the rest pose)".to_string();
    }
    let joints = |knee: bool| {
        let mut v: Vec<&str> = hinges
            .iter()
            .filter(|h| h.wedge.is_some() == knee)
            .map(|h| s.name(h.joint))
            .collect();
        v.dedup();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let from = if s.joints.iter().any(|j| j.bend.is_some()) {
        "declared"
    } else if standing.is_some() {
        "found in a standing pose built from the names, as the rest pose shows none"
    } else {
        "found in the rest pose"
    };
    format!("knees {}; elbows {}; {from}", joints(true), joints(false))
}
