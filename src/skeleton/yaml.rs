//! YAML skeleton plugins (`format: celcap-skeleton/1`), documented in `docs/skeleton-plugins.md`.

use std::collections::{BTreeMap, HashMap};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Segment, Skeleton, SkeletonPlugin};
use crate::error::{line_of, InputError};

pub const FORMAT: &str = "celcap-skeleton/1";

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SkeletonFile {
    pub format: String,
    pub id: String,
    #[serde(default)]
    pub description: String,
    /// Informative: the unit of the offsets (`m`, `cm`, `in`, `units`).
    #[serde(default)]
    pub units: Option<String>,
    pub joints: Vec<JointEntry>,
    /// Segments listed by name: the bones (named by their end joints) of each. An alternative to
    /// the per-joint `segment` field; a bone may be in one segment only.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub segments: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    pub rigid_triples: Vec<[String; 3]>,
    #[serde(default)]
    pub contacts: Vec<String>,
    #[serde(default)]
    pub mirror: Vec<[String; 2]>,
    #[serde(default)]
    pub click_order: Option<Vec<String>>,
    #[serde(default)]
    pub mesh: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointEntry {
    pub name: String,
    #[serde(default)]
    pub parent: Option<String>,
    /// Rest offset from the parent: `[x, y, z]`, y up, z toward the viewer.
    #[serde(default)]
    pub offset: Option<[f64; 3]>,
    /// Segment of the bone ending at this joint.
    #[serde(default)]
    pub segment: Option<String>,
    /// Joint-limit prior: the side toward which the next bone bends, in this joint's rest frame.
    #[serde(default)]
    pub bend: Option<[f64; 3]>,
}

/// Parses and validates a YAML skeleton from a string. Errors carry a line (and column where the
/// YAML parser gives one) but no file: the caller names the file.
pub fn parse(src: &str) -> Result<Skeleton, InputError> {
    let file: SkeletonFile = serde_yaml::from_str(src).map_err(|e| InputError::from_yaml(&e))?;
    build(&file, src)
}

fn joint_line(src: &str, name: &str) -> Option<usize> {
    line_of(src, &format!("name: {name}"))
        .or_else(|| line_of(src, &format!("name: \"{name}\"")))
        .or_else(|| line_of(src, name))
}

pub fn build(file: &SkeletonFile, src: &str) -> Result<Skeleton, InputError> {
    if file.format != FORMAT {
        return Err(
            InputError::new(format!("format is '{}', expected '{FORMAT}'", file.format))
                .at(line_of(src, "format:"), None),
        );
    }
    if file.id.trim().is_empty() {
        return Err(InputError::new("id is empty").at(line_of(src, "id:"), None));
    }
    let at_joint = |name: &str, e: InputError| e.at(joint_line(src, name), None);
    let mut tree = Vec::with_capacity(file.joints.len());
    for j in &file.joints {
        let off = DVec3::from(j.offset.unwrap_or([0.0; 3]));
        if j.parent.is_none() && off != DVec3::ZERO {
            return Err(at_joint(
                &j.name,
                InputError::new(format!(
                    "joint '{}': the root has no parent, so its offset must be zero or absent",
                    j.name
                )),
            ));
        }
        if j.parent.is_some() && j.offset.is_none() {
            return Err(at_joint(
                &j.name,
                InputError::new(format!("joint '{}': offset is missing", j.name)),
            ));
        }
        tree.push((j.name.clone(), j.parent.clone(), off));
    }
    let mut skel = Skeleton::from_tree(&file.id, &tree).map_err(|e| {
        // Point at the joint the message names.
        let name = e
            .message
            .split('\'')
            .nth(1)
            .map(str::to_string)
            .unwrap_or_default();
        let line = if name.is_empty() {
            None
        } else if e.message.contains("duplicate") {
            // Point at the second definition, the one to remove or rename.
            let needle = format!("name: {name}");
            src.lines()
                .enumerate()
                .filter(|(_, l)| l.contains(&needle))
                .nth(1)
                .map(|(i, _)| i + 1)
        } else {
            joint_line(src, &name)
        };
        e.at(line, None)
    })?;
    skel.description = file.description.clone();
    skel.mesh = file.mesh.clone();

    let names: HashMap<String, usize> = skel
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.clone(), i))
        .collect();
    let lookup = |name: &str, what: &str| -> Result<usize, InputError> {
        names.get(name).copied().ok_or_else(|| {
            InputError::new(format!("{what} names unknown joint '{name}'"))
                .at(line_of(src, name), None)
        })
    };

    // Segments, in order of first appearance.
    let mut seg_index: HashMap<String, usize> = HashMap::new();
    let mut segments: Vec<Segment> = Vec::new();
    let entries: HashMap<&str, &JointEntry> =
        file.joints.iter().map(|j| (j.name.as_str(), j)).collect();
    for j in 0..skel.joints.len() {
        let entry = entries[skel.joints[j].name.as_str()];
        if let Some(b) = entry.bend {
            let b = DVec3::from(b);
            if !b.is_finite() || b.length_squared() == 0.0 {
                return Err(at_joint(
                    &entry.name,
                    InputError::new(format!(
                        "joint '{}': bend must be a non-zero finite vector",
                        entry.name
                    )),
                ));
            }
            skel.joints[j].bend = Some(b.normalize());
        }
        if let Some(s) = &entry.segment {
            if skel.joints[j].parent.is_none() {
                return Err(at_joint(
                    &entry.name,
                    InputError::new(format!(
                        "joint '{}': the root ends no bone, so it has no segment",
                        entry.name
                    )),
                ));
            }
            let k = *seg_index.entry(s.clone()).or_insert_with(|| {
                segments.push(Segment {
                    name: s.clone(),
                    bones: Vec::new(),
                });
                segments.len() - 1
            });
            segments[k].bones.push(j);
            skel.joints[j].segment = Some(k);
        }
    }
    for (name, bones) in &file.segments {
        let k = *seg_index.entry(name.clone()).or_insert_with(|| {
            segments.push(Segment {
                name: name.clone(),
                bones: Vec::new(),
            });
            segments.len() - 1
        });
        for b in bones {
            let j = lookup(b, &format!("segment '{name}'"))?;
            if skel.joints[j].parent.is_none() {
                return Err(InputError::new(format!(
                    "segment '{name}': '{b}' is the root, which ends no bone"
                ))
                .at(line_of(src, &format!("{name}:")), None));
            }
            if let Some(other) = skel.joints[j].segment {
                return Err(InputError::new(format!(
                    "segment '{name}': bone '{b}' is already in segment '{}'",
                    segments[other].name
                ))
                .at(line_of(src, &format!("{name}:")), None));
            }
            segments[k].bones.push(j);
            skel.joints[j].segment = Some(k);
        }
    }
    skel.segments = segments;

    skel.rigid_triples = file
        .rigid_triples
        .iter()
        .map(|t| {
            Ok([
                lookup(&t[0], "rigid_triples")?,
                lookup(&t[1], "rigid_triples")?,
                lookup(&t[2], "rigid_triples")?,
            ])
        })
        .collect::<Result<_, InputError>>()?;
    for t in &skel.rigid_triples {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(InputError::new(format!(
                "rigid_triples: a triple names '{}' twice",
                skel.name(if t[0] == t[1] || t[0] == t[2] {
                    t[0]
                } else {
                    t[1]
                })
            ))
            .at(line_of(src, "rigid_triples"), None));
        }
    }
    skel.contacts = file
        .contacts
        .iter()
        .map(|c| lookup(c, "contacts"))
        .collect::<Result<_, _>>()?;
    skel.mirror_pairs = file
        .mirror
        .iter()
        .map(|p| Ok((lookup(&p[0], "mirror")?, lookup(&p[1], "mirror")?)))
        .collect::<Result<_, InputError>>()?;
    if let Some(order) = &file.click_order {
        skel.click_order = order
            .iter()
            .map(|c| lookup(c, "click_order"))
            .collect::<Result<_, _>>()?;
    }
    skel.validate()
        .map_err(|e| e.at(line_of(src, "click_order"), None))?;
    Ok(skel)
}

/// Writes a skeleton as a YAML plugin (used to turn a BVH, glTF or drawing into an editable file).
pub fn to_yaml(skel: &Skeleton) -> String {
    let file = SkeletonFile {
        format: FORMAT.to_string(),
        id: skel.id.clone(),
        description: skel.description.clone(),
        units: None,
        joints: skel
            .joints
            .iter()
            .map(|j| JointEntry {
                name: j.name.clone(),
                parent: j.parent.map(|p| skel.joints[p].name.clone()),
                offset: j.parent.map(|_| round3(j.offset)),
                segment: j.segment.map(|s| skel.segments[s].name.clone()),
                bend: j.bend.map(round3),
            })
            .collect(),
        segments: BTreeMap::new(),
        rigid_triples: skel
            .rigid_triples
            .iter()
            .map(|t| t.map(|j| skel.joints[j].name.clone()))
            .collect(),
        contacts: skel
            .contacts
            .iter()
            .map(|&j| skel.joints[j].name.clone())
            .collect(),
        mirror: skel
            .mirror_pairs
            .iter()
            .map(|&(a, b)| [skel.joints[a].name.clone(), skel.joints[b].name.clone()])
            .collect(),
        click_order: Some(
            skel.click_order
                .iter()
                .map(|&j| skel.joints[j].name.clone())
                .collect(),
        ),
        mesh: skel.mesh.clone(),
    };
    serde_yaml::to_string(&file).unwrap_or_default()
}

fn round3(v: DVec3) -> [f64; 3] {
    let r = |x: f64| (x * 1e6).round() / 1e6;
    [r(v.x), r(v.y), r(v.z)]
}

/// A YAML plugin held as text (embedded in the binary, or read from a file by the registry).
pub struct YamlPlugin {
    pub id: String,
    pub origin: String,
    pub source: String,
}

impl SkeletonPlugin for YamlPlugin {
    fn id(&self) -> &str {
        &self.id
    }
    fn origin(&self) -> String {
        self.origin.clone()
    }
    fn skeleton(&self) -> Result<Skeleton, InputError> {
        parse(&self.source).map_err(|e| e.in_file(&self.origin))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "format: celcap-skeleton/1
id: tiny
joints:
  - name: hips
  - name: spine
    parent: hips
    offset: [0, 1, 0]
    segment: body
  - name: head
    parent: spine
    offset: [0, 1, 0]
    segment: head
  - name: arm
    parent: spine
    offset: [1, 0, 0]
    segment: body
rigid_triples:
  - [spine, head, arm]
contacts: [hips]
";

    #[test]
    fn parses_segments_and_triples() {
        let s = parse(OK).unwrap();
        assert_eq!(s.segments.len(), 2);
        assert_eq!(s.segments[0].bones.len(), 2);
        assert_eq!(s.rigid_triples.len(), 1);
        assert_eq!(s.contacts, vec![0]);
        let back = parse(&to_yaml(&s)).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn unknown_field_has_a_line() {
        let bad = OK.replace("    segment: head", "    segmnet: head");
        let e = parse(&bad).unwrap_err();
        assert!(e.message.contains("segmnet"), "{e}");
        assert_eq!(e.location.line, Some(12));
    }

    #[test]
    fn unknown_parent_points_at_the_joint() {
        let bad = OK.replace(
            "parent: spine\n    offset: [1",
            "parent: spin\n    offset: [1",
        );
        let e = parse(&bad).unwrap_err();
        assert!(e.message.contains("unknown parent 'spin'"), "{e}");
        assert_eq!(e.location.line, Some(13));
    }
}
