//! Annotation sessions: the shot being annotated, the thing the terminal UI edits and every export
//! reads. [`model`] is the stored form, [`edit`] the invertible edits; [`Session`] holds a file,
//! its skeleton and the undo history.

pub mod diagnose;
pub mod edit;
pub mod file;
pub mod import;
pub mod inbetween;
pub mod model;
pub mod source;
pub mod store;

use glam::DVec2;

pub use edit::Edit;
pub use file::{looks_like_session, END_MARK};
pub use model::{
    BitSource, FrameAnnotation, FrameSource, Interpolation, JointMark, RootRange, RootStrategy,
    SessionFile,
};
pub use source::FramePictures;
pub use store::{OpenReport, SessionStore};

use crate::skeleton::Skeleton;
use crate::solve::{solve_observations, FrameObs, RootDepth, RootPlan, SolveOptions, Solved};

/// How a frame gets its joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameStatus {
    /// A key frame: its own clicks only.
    Key,
    /// Not a key, but with clicks of its own (others interpolated).
    Own,
    /// Joints interpolated between key frames.
    Inbetween,
    /// No joint at all (before the first key, after the last, or nothing clicked).
    Empty,
}

/// A session in memory: the file, its skeleton, and unlimited undo/redo for this run.
#[derive(Debug, Clone)]
pub struct Session {
    pub file: SessionFile,
    pub skeleton: Skeleton,
    /// Frames in the shot (from the pictures, or the file's `frame_count`, or the last annotated
    /// frame).
    pub frame_count: usize,
    undo: Vec<Edit>,
    redo: Vec<Edit>,
}

impl Session {
    pub fn new(file: SessionFile, skeleton: Skeleton, frame_count: usize) -> Session {
        let last = file.frames.keys().next_back().map_or(0, |&f| f + 1);
        Session {
            frame_count: frame_count
                .max(file.source.frame_count.unwrap_or(0))
                .max(last)
                .max(1),
            file,
            skeleton,
            undo: Vec::new(),
            redo: Vec::new(),
        }
    }

    /// Applies an edit and records it for undo. Returns false (and records nothing) for an edit
    /// that changes nothing.
    pub fn apply(&mut self, edit: Edit) -> bool {
        if edit.is_noop() {
            return false;
        }
        edit.apply(&mut self.file);
        self.undo.push(edit);
        self.redo.clear();
        true
    }

    /// Undoes the last edit; returns the edit that was applied to undo it (its inverse).
    pub fn undo(&mut self) -> Option<Edit> {
        let e = self.undo.pop()?;
        let inv = e.inverse();
        inv.apply(&mut self.file);
        self.redo.push(e);
        Some(inv)
    }

    /// Redoes the last undone edit; returns it.
    pub fn redo(&mut self) -> Option<Edit> {
        let e = self.redo.pop()?;
        e.apply(&mut self.file);
        self.undo.push(e.clone());
        Some(e)
    }

    /// The edit [`undo`](Self::undo) would undo.
    pub fn peek_undo(&self) -> Option<&Edit> {
        self.undo.last()
    }

    /// The edit [`redo`](Self::redo) would redo.
    pub fn peek_redo(&self) -> Option<&Edit> {
        self.redo.last()
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The observations of one frame from its own marks only (no in-betweens).
    pub fn own_observation(&self, frame: usize) -> FrameObs {
        let mut o = FrameObs::empty(self.skeleton.len());
        if let Some(f) = self.file.frames.get(&frame) {
            for (name, m) in &f.joints {
                let Some(j) = self.skeleton.index_of(name) else {
                    continue;
                };
                o.points[j] = m.at.map(|[u, v]| DVec2::new(u, v));
                o.depth[j] = m.user_depth();
            }
        }
        o
    }

    /// The observations of one frame, in-betweens included (see [`observations`](Self::observations)).
    pub fn observation(&self, frame: usize) -> FrameObs {
        let keys = inbetween::joint_keys(&self.file, &self.skeleton);
        let start = self
            .file
            .source
            .picture_starts(frame + 1)
            .get(frame)
            .copied()
            .unwrap_or(frame);
        self.observation_with(frame, start, &keys)
    }

    /// Frame `frame`'s observations; `start` is the first frame of the picture shown on it.
    fn observation_with(
        &self,
        frame: usize,
        start: usize,
        keys: &[inbetween::JointKeys],
    ) -> FrameObs {
        let mut o = self.own_observation(frame);
        if self.file.is_key(frame) {
            return o;
        }
        // A held picture: its later frames show the drawing of its first.
        let held = (start < frame).then(|| self.observation_with(start, start, keys));
        for (j, k) in keys.iter().enumerate() {
            if o.points[j].is_some() || self.own_mark_hides(frame, j) {
                continue;
            }
            if let Some(h) = &held {
                if h.points[j].is_some() || self.own_mark_hides(start, j) {
                    o.points[j] = h.points[j];
                    if o.depth[j].is_none() {
                        o.depth[j] = h.depth[j];
                    }
                    continue;
                }
            }
            if let Some((p, d)) = k.at(frame, self.file.interpolation) {
                o.points[j] = Some(p);
                if o.depth[j].is_none() {
                    o.depth[j] = d;
                }
            }
        }
        o
    }

    /// A mark of the joint on the frame that says "occluded" with no position: the user said
    /// there is nothing to interpolate here.
    fn own_mark_hides(&self, frame: usize, joint: usize) -> bool {
        self.file
            .mark(frame, self.skeleton.name(joint))
            .is_some_and(|m| m.at.is_none())
    }

    /// The observations of every frame: key frames give their own marks; any other frame its own
    /// marks where it has them and, for the other joints, positions interpolated between the
    /// key frames around it that have the joint (linear or spline per the file's
    /// `interpolation`), with the near/far bit of the nearer key. A frame that shows a held
    /// picture after its first frame (the source's `hold`, `holds`) takes, for a joint it has no
    /// mark of its own for, what the picture's first frame shows: the drawing does not move.
    pub fn observations(&self) -> Vec<FrameObs> {
        let keys = inbetween::joint_keys(&self.file, &self.skeleton);
        let starts = self.file.source.picture_starts(self.frame_count);
        (0..self.frame_count)
            .map(|f| self.observation_with(f, starts[f], &keys))
            .collect()
    }

    /// Whether the animator can give joint `joint`'s near/far bit on frame `frame`: where they
    /// placed it (a bit belongs to a placed joint; an in-between takes its keys').
    pub fn can_give_bit(&self, frame: usize, joint: usize) -> bool {
        self.file
            .mark(frame, self.skeleton.name(joint))
            .is_some_and(|m| m.at.is_some())
    }

    /// Per frame and joint, [`Session::can_give_bit`].
    pub fn bits_to_give(&self) -> Vec<Vec<bool>> {
        (0..self.frame_count)
            .map(|f| {
                (0..self.skeleton.len())
                    .map(|j| self.can_give_bit(f, j))
                    .collect()
            })
            .collect()
    }

    /// How a frame gets its joints.
    pub fn frame_status(&self, frame: usize) -> FrameStatus {
        self.status_with(frame, &self.observation(frame))
    }

    /// How every frame gets its joints.
    pub fn frame_statuses(&self) -> Vec<FrameStatus> {
        self.observations()
            .iter()
            .enumerate()
            .map(|(f, o)| self.status_with(f, o))
            .collect()
    }

    fn status_with(&self, frame: usize, o: &FrameObs) -> FrameStatus {
        if self.file.is_key(frame) {
            return FrameStatus::Key;
        }
        let own = self
            .file
            .frames
            .get(&frame)
            .is_some_and(|f| f.joints.values().any(|m| m.at.is_some()));
        if o.points.iter().all(|p| p.is_none()) {
            FrameStatus::Empty
        } else if own {
            FrameStatus::Own
        } else {
            FrameStatus::Inbetween
        }
    }

    /// The edit that writes the bits a solve chose (where the user set none) back into the
    /// session as proposed bits (`near?`/`far?`), on the marks the frames have of their own.
    /// User bits are never touched. An empty batch when nothing changes.
    pub fn edit_proposed_bits(&self, solved: &Solved) -> Edit {
        let mut edits = Vec::new();
        for (&frame, ann) in &self.file.frames {
            let (Some(bits), Some(prop)) = (
                solved.solution.bits.get(frame),
                solved.solution.proposed.get(frame),
            ) else {
                continue;
            };
            for (name, m) in &ann.joints {
                let Some(j) = self.skeleton.index_of(name) else {
                    continue;
                };
                if m.at.is_none()
                    || m.user_depth().is_some()
                    || !prop.get(j).copied().unwrap_or(false)
                {
                    continue;
                }
                let Some(&b) = bits.get(j) else { continue };
                let new = JointMark {
                    depth: Some((b, BitSource::Proposed)),
                    ..*m
                };
                if new != *m {
                    edits.push(Edit::Joint {
                        frame,
                        joint: name.clone(),
                        old: Some(*m),
                        new: Some(new),
                    });
                }
            }
        }
        Edit::Batch { edits }
    }

    /// Seconds of every frame.
    pub fn times(&self) -> Vec<f64> {
        let fps = if self.file.source.fps > 0.0 {
            self.file.source.fps
        } else {
            24.0
        };
        (0..self.frame_count).map(|f| f as f64 / fps).collect()
    }

    /// The solve options the session's settings give.
    pub fn solve_options(&self) -> SolveOptions {
        let segment_scales = self
            .skeleton
            .segments
            .iter()
            .map(|s| self.file.scale.segments.get(&s.name).and_then(|x| x.user))
            .collect();
        let mut plan = RootPlan::default();
        for r in &self.file.root_depth {
            let strategy = match &r.strategy {
                RootStrategy::Manual { z } => RootDepth::Manual { z: *z },
                RootStrategy::Contact { joint } => match self.skeleton.index_of(joint) {
                    Some(j) => RootDepth::Contact { joint: j },
                    None => continue,
                },
                RootStrategy::Velocity => RootDepth::Velocity,
                RootStrategy::Scale { distance } => RootDepth::Scale {
                    distance: *distance,
                },
            };
            plan.ranges
                .push((r.start..r.end.saturating_add(1), strategy));
        }
        SolveOptions {
            pixels_per_unit: self.file.scale.pixels_per_unit,
            segment_scales,
            root: plan,
            smoothing: None,
            doubts: false,
        }
    }

    /// Solves the whole shot.
    pub fn solve(&self) -> Option<Solved> {
        self.solve_with(&self.solve_options())
    }

    /// Solves the whole shot with these options (the session's, changed).
    fn solve_with(&self, options: &SolveOptions) -> Option<Solved> {
        solve_observations(&self.skeleton, &self.observations(), &self.times(), options)
    }

    /// The proposed near/far bit the solve is least sure of, where an answer is worth most
    /// ([`crate::solve::ask::doubtful_bits`]), on a frame where the joint is placed (a bit is
    /// given on a mark; an in-between takes its key's): its frame and joint, and the bit proposed.
    pub fn most_doubtful_bit(&self) -> Option<(usize, usize, crate::solve::Depth)> {
        let options = SolveOptions {
            doubts: true,
            ..self.solve_options()
        };
        let solved = self.solve_with(&options)?;
        crate::solve::ask::doubtful_bits(&self.skeleton, &solved.solution)
            .into_iter()
            .find(|d| self.can_give_bit(d.frame, d.joint))
            .and_then(|d| {
                let bit = *solved.solution.bits.get(d.frame)?.get(d.joint)?;
                Some((d.frame, d.joint, bit))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::load_skeleton;
    use crate::solve::Depth;

    fn session() -> Session {
        let file = SessionFile::new("human", FrameSource::default());
        Session::new(file, load_skeleton("human").unwrap(), 10)
    }

    fn click(s: &mut Session, frame: usize, joint: &str, u: f64, v: f64, d: Option<Depth>) {
        let m = JointMark {
            at: Some([u, v]),
            depth: d.map(|d| (d, BitSource::User)),
            occluded: false,
        };
        let e = s.file.edit_joint(frame, joint, Some(m));
        assert!(s.apply(e));
    }

    #[test]
    fn in_betweens_are_interpolated_between_keys_only() {
        let mut s = session();
        click(&mut s, 2, "Hips", 100.0, 50.0, None);
        click(&mut s, 2, "Spine", 100.0, 30.0, Some(Depth::Near));
        click(&mut s, 6, "Hips", 140.0, 50.0, None);
        click(&mut s, 6, "Spine", 140.0, 30.0, Some(Depth::Far));
        s.apply(s.file.edit_interpolation(Interpolation::Linear));
        let obs = s.observations();
        assert_eq!(obs.len(), 10);
        assert_eq!(obs[4].points[0], Some(DVec2::new(120.0, 50.0)));
        assert_eq!(obs[3].depth[1], Some(Depth::Near));
        assert_eq!(obs[5].depth[1], Some(Depth::Far));
        assert!(obs[1].points[0].is_none() && obs[7].points[0].is_none());
        assert_eq!(s.frame_status(2), FrameStatus::Key);
        assert_eq!(s.frame_status(4), FrameStatus::Inbetween);
        assert_eq!(s.frame_status(8), FrameStatus::Empty);
        // An edit on an in-between makes it a key: its own clicks only from then on.
        click(&mut s, 4, "Hips", 0.0, 0.0, None);
        assert!(s.file.is_key(4));
        let o = s.observation(4);
        assert_eq!(o.points[0], Some(DVec2::ZERO));
        assert!(o.points[1].is_none());
        assert_eq!(s.observation(3).points[0], Some(DVec2::new(50.0, 25.0)));
    }

    /// On twos, a frame showing the second half of a held picture shows its first frame's
    /// drawing: the key's marks, or the in-between of the picture's first frame.
    #[test]
    fn a_held_picture_shows_its_first_frames_joints() {
        let source = FrameSource {
            frames: Some("frames".into()),
            hold: 2,
            holds: std::collections::BTreeMap::from([(1, 3)]),
            ..FrameSource::default()
        };
        // Pictures start at frames 0, 2 (held for 3), 5, 7, 9.
        assert_eq!(
            source.picture_starts(10),
            vec![0, 0, 2, 2, 2, 5, 5, 7, 7, 9]
        );
        assert_eq!(FrameSource::default().picture_starts(3), vec![0, 1, 2]);
        let file = SessionFile::new("human", source);
        let mut s = Session::new(file, load_skeleton("human").unwrap(), 10);
        click(&mut s, 0, "Hips", 100.0, 50.0, Some(Depth::Near));
        click(&mut s, 9, "Hips", 190.0, 50.0, None);
        s.apply(s.file.edit_interpolation(Interpolation::Linear));
        let obs = s.observations();
        let u = |f: usize| obs[f].points[0].unwrap().x;
        assert_eq!((u(0), u(1)), (100.0, 100.0));
        assert_eq!(obs[1].depth[0], Some(Depth::Near));
        // Picture 1 (frames 2-4) is the in-between of frame 2; picture 2 that of frame 5.
        assert_eq!((u(2), u(3), u(4)), (120.0, 120.0, 120.0));
        assert_eq!((u(5), u(6)), (150.0, 150.0));
        assert_eq!(s.observation(6).points[0], obs[6].points[0]);
        // A mark of its own on a held frame wins.
        click(&mut s, 3, "Hips", 0.0, 0.0, None);
        assert_eq!(s.observation(3).points[0], Some(DVec2::ZERO));
    }

    /// A bit can be given where the joint is placed: not on an in-between (it takes its keys'),
    /// nor for a joint a key frame leaves out.
    #[test]
    fn bits_can_be_given_where_joints_are_placed() {
        let mut s = session();
        click(&mut s, 2, "Hips", 100.0, 50.0, None);
        click(&mut s, 2, "Spine", 100.0, 30.0, None);
        click(&mut s, 6, "Hips", 140.0, 50.0, None);
        let spine = s.skeleton.index_of("Spine").unwrap();
        let give = s.bits_to_give();
        assert_eq!(give.len(), 10);
        assert!(give[2][0] && give[2][spine]);
        assert!(give[6][0] && !give[6][spine]);
        assert!(!give[4][0] && !give[4][spine], "an in-between");
        assert_eq!(give[2][spine], s.can_give_bit(2, spine));
    }

    #[test]
    fn proposed_bits_are_written_back_without_touching_user_bits() {
        let mut s = session();
        click(&mut s, 0, "Hips", 100.0, 100.0, None);
        click(&mut s, 0, "Spine", 100.0, 80.0, Some(Depth::Far));
        click(&mut s, 0, "Chest", 100.0, 50.0, None);
        click(&mut s, 0, "LeftShoulder", 120.0, 30.0, None);
        click(&mut s, 0, "RightShoulder", 80.0, 30.0, None);
        let solved = s.solve().unwrap();
        let e = s.edit_proposed_bits(&solved);
        assert!(s.apply(e));
        let spine = s.file.mark(0, "Spine").unwrap();
        assert_eq!(spine.depth, Some((Depth::Far, BitSource::User)));
        let chest = s.file.mark(0, "Chest").unwrap();
        assert!(matches!(chest.depth, Some((_, BitSource::Proposed))));
        assert!(
            s.file.mark(0, "Hips").unwrap().depth.is_none(),
            "the root has no bit"
        );
        // Proposed bits are not fed back as the user's.
        assert!(s.own_observation(0).depth[2].is_none());
        let text = file::to_yaml(&s.file);
        assert!(
            text.contains("Chest: 100.0 50.0 near?") || text.contains("Chest: 100.0 50.0 far?")
        );
    }
}
