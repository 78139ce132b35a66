//! AnimatedDrawings `char_cfg.yaml`: a drawing's size and its joints
//! (`skeleton: [{name, parent, loc: [x, y]}]`, pixels, y down). It imports as one key frame, and
//! can become a skeleton plugin: its topology, bone lengths from the drawing, z offsets 0.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::Deserialize;

use super::imported::{Imported, ImportedFrame, Point2};
use crate::error::{line_of, InputError};
use crate::skeleton::{Segment, Skeleton};

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CharCfg {
    #[serde(default)]
    pub width: Option<f64>,
    #[serde(default)]
    pub height: Option<f64>,
    pub skeleton: Vec<CharJoint>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CharJoint {
    pub name: String,
    #[serde(default)]
    pub parent: Option<String>,
    pub loc: [f64; 2],
}

/// Whether YAML text looks like a char_cfg (a `skeleton:` list of joints with `loc`).
pub fn looks_like(src: &str) -> bool {
    src.lines().any(|l| l.starts_with("skeleton:")) && src.contains("loc:")
}

/// Parses and checks a char_cfg.yaml. Errors carry line (and column from the YAML parser).
pub fn parse(src: &str) -> Result<CharCfg, InputError> {
    let cfg: CharCfg = serde_yaml::from_str(src).map_err(|e| InputError::from_yaml(&e))?;
    if cfg.skeleton.is_empty() {
        return Err(InputError::new("char_cfg: the skeleton has no joints")
            .at(line_of(src, "skeleton"), None));
    }
    let mut names = std::collections::HashSet::new();
    for j in &cfg.skeleton {
        let here = || line_of(src, &format!("name: {}", j.name));
        if !names.insert(j.name.as_str()) {
            return Err(
                InputError::new(format!("char_cfg: joint '{}' appears twice", j.name))
                    .at(here(), None),
            );
        }
        if !(j.loc[0].is_finite() && j.loc[1].is_finite()) {
            return Err(InputError::new(format!(
                "char_cfg: joint '{}': loc is not finite",
                j.name
            ))
            .at(here(), None));
        }
    }
    for j in &cfg.skeleton {
        if let Some(p) = &j.parent {
            if !names.contains(p.as_str()) {
                return Err(InputError::new(format!(
                    "char_cfg: joint '{}': parent '{p}' is not a joint",
                    j.name
                ))
                .at(line_of(src, &format!("parent: {p}")), None));
            }
        }
    }
    if cfg.skeleton.iter().filter(|j| j.parent.is_none()).count() != 1 {
        return Err(InputError::new(
            "char_cfg: the skeleton needs exactly one joint with 'parent: null'",
        )
        .at(line_of(src, "skeleton"), None));
    }
    Ok(cfg)
}

impl CharCfg {
    /// The drawing's joints as one frame.
    pub fn imported(&self) -> Imported {
        let joints: BTreeMap<String, Point2> = self
            .skeleton
            .iter()
            .map(|j| (j.name.clone(), Point2::visible(j.loc[0], j.loc[1])))
            .collect();
        Imported {
            kind: "char_cfg".into(),
            frames: vec![ImportedFrame {
                index: 0,
                image: Some("texture.png".into()),
                joints,
            }],
            image_size: match (self.width, self.height) {
                (Some(w), Some(h)) => Some([w, h]),
                _ => None,
            },
            ..Default::default()
        }
    }

    /// A skeleton with the drawing's topology and bone lengths: offsets in pixels of the drawing
    /// (x right, y up), z 0; segments `arms`, `legs`, `body` by joint name; the joints named
    /// `*foot*`/`*hand*` as contacts; `left_`/`right_` pairs mirrored. Rigid triples are the
    /// derived ones that are not degenerate (two joints drawn on the same spot).
    pub fn skeleton(&self, id: &str) -> Result<Skeleton, InputError> {
        let loc: BTreeMap<&str, [f64; 2]> = self
            .skeleton
            .iter()
            .map(|j| (j.name.as_str(), j.loc))
            .collect();
        let joints: Vec<(String, Option<String>, DVec3)> = self
            .skeleton
            .iter()
            .map(|j| {
                let off = match &j.parent {
                    Some(p) => {
                        let (a, b) = (j.loc, loc[p.as_str()]);
                        DVec3::new(a[0] - b[0], -(a[1] - b[1]), 0.0)
                    }
                    None => DVec3::ZERO,
                };
                (j.name.clone(), j.parent.clone(), off)
            })
            .collect();
        let mut s = Skeleton::from_tree(id, &joints)?;
        s.description = "from an AnimatedDrawings char_cfg.yaml: bone lengths in pixels of the drawing, z offsets 0 (edit them)".into();
        let seg_of = |name: &str| -> &'static str {
            let n = name.to_ascii_lowercase();
            if ["shoulder", "elbow", "hand", "wrist", "arm"]
                .iter()
                .any(|k| n.contains(k))
            {
                "arms"
            } else if ["knee", "foot", "ankle", "leg", "toe"]
                .iter()
                .any(|k| n.contains(k))
                || (n.contains("hip") && (n.contains("left") || n.contains("right")))
            {
                "legs"
            } else {
                "body"
            }
        };
        for name in ["body", "arms", "legs"] {
            s.segments.push(Segment {
                name: name.into(),
                bones: Vec::new(),
            });
        }
        for j in 1..s.len() {
            let k = match seg_of(&s.joints[j].name) {
                "body" => 0,
                "arms" => 1,
                _ => 2,
            };
            s.joints[j].segment = Some(k);
            s.segments[k].bones.push(j);
        }
        s.segments.retain(|g| !g.bones.is_empty());
        // Renumber segment indices after the retain.
        let names: Vec<String> = s.segments.iter().map(|g| g.name.clone()).collect();
        for j in 1..s.len() {
            let n = seg_of(&s.joints[j].name);
            s.joints[j].segment = names.iter().position(|g| g == n);
        }
        s.contacts = (0..s.len())
            .filter(|&j| {
                let n = s.joints[j].name.to_ascii_lowercase();
                n.contains("foot") || n.contains("hand")
            })
            .collect();
        for j in 0..s.len() {
            let n = &s.joints[j].name;
            if let Some(rest) = n.strip_prefix("left_") {
                if let Some(k) = s.index_of(&format!("right_{rest}")) {
                    s.mirror_pairs.push((j, k));
                }
            }
        }
        let pos = s.rest_positions();
        s.rigid_triples.retain(|t| {
            let d = |a: usize, b: usize| (pos[a] - pos[b]).length();
            d(t[0], t[1]) > 1e-9 && d(t[1], t[2]) > 1e-9 && d(t[0], t[2]) > 1e-9
        });
        s.validate()?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "height: 100\nwidth: 50\nskeleton:\n- loc: [10, 10]\n  name: root\n  parent: null\n- loc: [10, 40]\n  name: left_knee\n  parent: root\n- loc: [20, 40]\n  name: right_knee\n  parent: root\n";

    #[test]
    fn reads_and_makes_a_skeleton() {
        let c = parse(SRC).unwrap();
        let im = c.imported();
        assert_eq!(im.frames[0].joints["left_knee"].at, [10.0, 40.0]);
        let s = c.skeleton("d").unwrap();
        assert_eq!(
            s.joints[s.index_of("left_knee").unwrap()].offset,
            DVec3::new(0.0, -30.0, 0.0)
        );
        assert_eq!(s.mirror_pairs.len(), 1);
    }

    #[test]
    fn malformed_input_is_refused_with_a_line() {
        let e = parse(&SRC.replace("parent: root\n- loc: [20", "parent: nobody\n- loc: [20"))
            .unwrap_err();
        assert!(
            e.message.contains("nobody") && e.location.line.is_some(),
            "{e}"
        );
        let e = parse(&SRC.replace("[10, 40]", "[10]")).unwrap_err();
        assert!(
            e.location.line.is_some() && e.location.column.is_some(),
            "{e}"
        );
        let e = parse(&SRC.replace("right_knee", "left_knee")).unwrap_err();
        assert!(e.message.contains("twice"), "{e}");
        let e = parse(&SRC.replace("parent: root\n- loc: [20", "parent: null\n- loc: [20"))
            .unwrap_err();
        assert!(e.message.contains("exactly one"), "{e}");
        assert!(parse("skeleton: [").is_err());
    }
}
