//! Annotation sessions: the shot being annotated, the thing the terminal UI edits and every export
//! reads. [`model`] is the stored form, [`edit`] the invertible edits; [`Session`] holds a file,
//! its skeleton and the undo history.

pub mod edit;
pub mod file;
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

    /// The observations of every frame: key frames' own marks; other frames get their own marks
    /// where they have them.
    pub fn observations(&self) -> Vec<FrameObs> {
        (0..self.frame_count)
            .map(|f| self.own_observation(f))
            .collect()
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
        }
    }

    /// Solves the whole shot.
    pub fn solve(&self) -> Option<Solved> {
        solve_observations(
            &self.skeleton,
            &self.observations(),
            &self.times(),
            &self.solve_options(),
        )
    }
}
