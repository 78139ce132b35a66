//! Edits are data with inverses: every change to a session is an [`Edit`] that knows the value it
//! replaces, so undo is applying the inverse, and the journal is a list of edits.

use serde::{Deserialize, Serialize};

use super::model::{Interpolation, JointMark, RootRange, SessionFile};

/// One change to a session. Each variant holds the old and the new value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "edit", rename_all = "snake_case")]
pub enum Edit {
    /// Place, move, delete, flip the bit of, or occlude one joint on one frame.
    Joint {
        frame: usize,
        joint: String,
        old: Option<JointMark>,
        new: Option<JointMark>,
    },
    /// Mark or unmark a key frame.
    Key { frame: usize, old: bool, new: bool },
    /// The user's override of a segment's scale factor.
    SegmentScale {
        segment: String,
        old: Option<f64>,
        new: Option<f64>,
    },
    /// The user's global pixels per unit.
    GlobalScale { old: Option<f64>, new: Option<f64> },
    /// The root-depth ranges.
    RootDepth {
        old: Vec<RootRange>,
        new: Vec<RootRange>,
    },
    /// The in-between interpolation.
    Interpolation {
        old: Interpolation,
        new: Interpolation,
    },
    /// Several edits as one step (undone together).
    Batch { edits: Vec<Edit> },
}

impl Edit {
    /// The edit that undoes this one.
    pub fn inverse(&self) -> Edit {
        match self.clone() {
            Edit::Joint {
                frame,
                joint,
                old,
                new,
            } => Edit::Joint {
                frame,
                joint,
                old: new,
                new: old,
            },
            Edit::Key { frame, old, new } => Edit::Key {
                frame,
                old: new,
                new: old,
            },
            Edit::SegmentScale { segment, old, new } => Edit::SegmentScale {
                segment,
                old: new,
                new: old,
            },
            Edit::GlobalScale { old, new } => Edit::GlobalScale { old: new, new: old },
            Edit::RootDepth { old, new } => Edit::RootDepth { old: new, new: old },
            Edit::Interpolation { old, new } => Edit::Interpolation { old: new, new: old },
            Edit::Batch { edits } => Edit::Batch {
                edits: edits.iter().rev().map(Edit::inverse).collect(),
            },
        }
    }

    /// Applies the edit (sets the new values).
    pub fn apply(&self, file: &mut SessionFile) {
        match self {
            Edit::Joint {
                frame, joint, new, ..
            } => {
                match new {
                    Some(m) => {
                        let mut m = *m;
                        // A joint without a position is an occluded one (the file says so).
                        if m.at.is_none() {
                            m.occluded = true;
                        }
                        file.frames
                            .entry(*frame)
                            .or_default()
                            .joints
                            .insert(joint.clone(), m);
                    }
                    None => {
                        if let Some(f) = file.frames.get_mut(frame) {
                            f.joints.remove(joint);
                        }
                    }
                }
                file.tidy(*frame);
            }
            Edit::Key { frame, new, .. } => {
                file.frames.entry(*frame).or_default().key = *new;
                file.tidy(*frame);
            }
            Edit::SegmentScale { segment, new, .. } => {
                let e = file.scale.segments.entry(segment.clone()).or_default();
                e.user = *new;
                if e.user.is_none() && e.estimated.is_none() {
                    file.scale.segments.remove(segment);
                }
            }
            Edit::GlobalScale { new, .. } => file.scale.pixels_per_unit = *new,
            Edit::RootDepth { new, .. } => file.root_depth = new.clone(),
            Edit::Interpolation { new, .. } => file.interpolation = *new,
            Edit::Batch { edits } => edits.iter().for_each(|e| e.apply(file)),
        }
    }

    /// Checks the new values can be stored: finite coordinates, positive scales, root ranges in
    /// order with finite parameters.
    pub fn check(&self) -> Result<(), String> {
        let positive = |v: &Option<f64>, what: &str| match v {
            Some(x) if !(x.is_finite() && *x > 0.0) => {
                Err(format!("{what} must be a positive number, not {x}"))
            }
            _ => Ok(()),
        };
        match self {
            Edit::Joint {
                frame, joint, new, ..
            } => {
                if joint.trim().is_empty() || joint.contains(['\n', '\r']) {
                    return Err(format!("frame {frame}: '{joint}' is not a joint name"));
                }
                if let Some(JointMark {
                    at: Some([u, v]), ..
                }) = new
                {
                    if !(u.is_finite() && v.is_finite()) {
                        return Err(format!(
                            "frame {frame}, {joint}: coordinates must be finite, not {u} {v}"
                        ));
                    }
                }
                Ok(())
            }
            Edit::Key { .. } | Edit::Interpolation { .. } => Ok(()),
            Edit::SegmentScale { segment, new, .. } => {
                positive(new, &format!("the scale of segment '{segment}'"))
            }
            Edit::GlobalScale { new, .. } => positive(new, "pixels per unit"),
            Edit::RootDepth { new, .. } => {
                for r in new {
                    if r.start > r.end {
                        return Err(format!(
                            "root depth range {}..{} starts after it ends",
                            r.start, r.end
                        ));
                    }
                    match &r.strategy {
                        super::model::RootStrategy::Manual { z } if !z.is_finite() => {
                            return Err(format!("root depth z must be finite, not {z}"))
                        }
                        super::model::RootStrategy::Scale { distance }
                            if !(distance.is_finite() && *distance > 0.0) =>
                        {
                            return Err(format!(
                                "root depth distance must be a positive number, not {distance}"
                            ))
                        }
                        _ => {}
                    }
                }
                Ok(())
            }
            Edit::Batch { edits } => edits.iter().try_for_each(Edit::check),
        }
    }

    /// Whether applying it changes nothing.
    pub fn is_noop(&self) -> bool {
        match self {
            Edit::Joint { old, new, .. } => old == new,
            Edit::Key { old, new, .. } => old == new,
            Edit::SegmentScale { old, new, .. } => old == new,
            Edit::GlobalScale { old, new } => old == new,
            Edit::RootDepth { old, new } => old == new,
            Edit::Interpolation { old, new } => old == new,
            Edit::Batch { edits } => edits.iter().all(Edit::is_noop),
        }
    }

    /// The frames it touches (for redrawing and re-solving only what changed); `None`: all.
    pub fn frames(&self) -> Option<Vec<usize>> {
        match self {
            Edit::Joint { frame, .. } | Edit::Key { frame, .. } => Some(vec![*frame]),
            Edit::Batch { edits } => {
                let mut out = Vec::new();
                for e in edits {
                    out.extend(e.frames()?);
                }
                Some(out)
            }
            _ => None,
        }
    }
}

/// Builders that read the old value from the session, so callers only say what they want.
impl SessionFile {
    /// Sets (or with `None` removes) a joint's mark; the frame becomes a key frame.
    pub fn edit_joint(&self, frame: usize, joint: &str, new: Option<JointMark>) -> Edit {
        let set = Edit::Joint {
            frame,
            joint: joint.to_string(),
            old: self.mark(frame, joint).copied(),
            new,
        };
        if self.is_key(frame) {
            set
        } else {
            Edit::Batch {
                edits: vec![
                    Edit::Key {
                        frame,
                        old: false,
                        new: true,
                    },
                    set,
                ],
            }
        }
    }

    pub fn edit_key(&self, frame: usize, new: bool) -> Edit {
        Edit::Key {
            frame,
            old: self.is_key(frame),
            new,
        }
    }

    pub fn edit_segment_scale(&self, segment: &str, new: Option<f64>) -> Edit {
        Edit::SegmentScale {
            segment: segment.to_string(),
            old: self.scale.segments.get(segment).and_then(|s| s.user),
            new,
        }
    }

    pub fn edit_global_scale(&self, new: Option<f64>) -> Edit {
        Edit::GlobalScale {
            old: self.scale.pixels_per_unit,
            new,
        }
    }

    pub fn edit_root_depth(&self, new: Vec<RootRange>) -> Edit {
        Edit::RootDepth {
            old: self.root_depth.clone(),
            new,
        }
    }

    pub fn edit_interpolation(&self, new: Interpolation) -> Edit {
        Edit::Interpolation {
            old: self.interpolation,
            new,
        }
    }

    /// Copies every joint of frame `from` onto frame `to` (replacing what `to` had); `to` becomes
    /// a key frame.
    pub fn edit_copy_frame(&self, from: usize, to: usize) -> Edit {
        let src = self
            .frames
            .get(&from)
            .map(|f| f.joints.clone())
            .unwrap_or_default();
        let dst = self
            .frames
            .get(&to)
            .map(|f| f.joints.clone())
            .unwrap_or_default();
        let mut edits = Vec::new();
        if !self.is_key(to) {
            edits.push(self.edit_key(to, true));
        }
        for (name, old) in &dst {
            if !src.contains_key(name) {
                edits.push(Edit::Joint {
                    frame: to,
                    joint: name.clone(),
                    old: Some(*old),
                    new: None,
                });
            }
        }
        for (name, new) in &src {
            edits.push(Edit::Joint {
                frame: to,
                joint: name.clone(),
                old: dst.get(name).copied(),
                new: Some(*new),
            });
        }
        Edit::Batch { edits }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::model::FrameSource;

    #[test]
    fn an_edit_and_its_inverse_leave_the_file_as_it_was() {
        let mut f = SessionFile::new("human", FrameSource::default());
        let before = f.clone();
        let e = f.edit_joint(3, "Hips", Some(JointMark::at(1.0, 2.0)));
        e.apply(&mut f);
        assert!(f.is_key(3));
        assert_eq!(f.mark(3, "Hips"), Some(&JointMark::at(1.0, 2.0)));
        e.inverse().apply(&mut f);
        assert_eq!(f, before);
    }
}
