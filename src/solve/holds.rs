//! Held drawings: consecutive frames that show one drawing (animation on twos or threes, a held
//! pose), told from the clicks alone, and solved as one frame.
//!
//! Cel animation is often drawn on twos (each drawing shown for two frames at 24 fps) or holds a
//! pose for a while. An animator clicks every frame, so a held drawing is clicked two or more
//! times, each time with its own click noise. Solved frame by frame, the steps between drawings
//! read as motion and the repeated clicks as noise around it; the mean of a held drawing's clicks
//! is the drawing with its noise divided by the square root of their number, and one frame per
//! drawing gives the near/far inference and the smoothing the drawings' own timing. So the
//! frames of a held drawing are merged ([`merge`]) into one before the solve, and its answer is
//! given to each of them ([`expand`]).
//!
//! Frames are one drawing when their clicks differ from the first frame's, and from the frame
//! before, by no more than the click noise explains ([`HOLD_RATIO`]), and the frames before and
//! after differ from them clearly ([`HOLD_STEP`]): a drawing replaced by the next, not a pose
//! eased into or out of.

use glam::DVec2;

use super::par::map_chunks;
use super::shot::ShotSolution;
use super::{Depth, FrameObs};

/// Frames are one drawing when the mean squared difference of their clicks is below this many
/// times what two clicks of one drawing differ by on average (`4 s^2` for a noise of `s` pixels
/// per coordinate). With some 25 joints the mean of a held pair's differences is within 20 % of
/// `4 s^2`. On the accuracy benchmark (1 px, first-frame bits, scale given; ten seeds on ones,
/// four on twos and threes, `--hold N`; before [`HOLD_STEP`]): 1.0 34.62 / 35.39 / 35.82 mm, 1.25 34.02 / 35.36 /
/// 35.82, 1.5 33.98 / 35.61 / 36.23, 2 34.36 / 35.90 / 36.66, 3 34.51 / 36.87 / 36.88 (without
/// merging 34.70 / 42.14 / 47.54).
pub const HOLD_RATIO: f64 = 1.5;

/// A held drawing is one between steps: the frames before and after it differ from its own by
/// at least this many times [`HOLD_RATIO`]'s limit. A pose eased into or out of (a slow start, the
/// bottom of a crouch) is not one drawing shown twice, and solved as one frame its timing would
/// be squeezed. On the accuracy benchmark (as above, `HOLD_RATIO` 1.5): with no such condition
/// 33.98 / 35.61 / 36.23 mm, but a crouch's planted feet and an arm swung from hanging were read
/// worse (two tests of `tests/temporal.rs`); 1.0 34.70 / 36.58 / 37.64, 1.5 34.72 / 36.88 /
/// 37.65 (one of those tests failing either way), 2 34.73 / 37.41 / 37.51, 3 34.71 / 37.44 /
/// 37.98, 4 34.71 / 37.81 / 38.41.
pub const HOLD_STEP: f64 = 2.0;

/// At least this many joints clicked in both frames for two frames to be told one drawing (the
/// mean of fewer squared differences is too loose a measure of the noise).
pub const HOLD_MIN_JOINTS: usize = 3;

/// The frames as runs `start..end` of one drawing each, in order and covering every frame (a
/// frame on its own is a run of one), for clicks with a noise of `noise_px` pixels per coordinate.
/// Frames whose user bits differ (both set, not the same: anywhere in the run) are never one
/// drawing. With no noise every frame is a run of its own.
pub fn held_runs(frames: &[FrameObs], noise_px: f64) -> Vec<(usize, usize)> {
    let n = frames.len();
    let limit = HOLD_RATIO * 4.0 * noise_px * noise_px;
    let same = |a: &FrameObs, b: &FrameObs| {
        difference(a, b).is_some_and(|(d, count)| count >= HOLD_MIN_JOINTS && d < limit)
    };
    // A frame's bits agree with the bits set so far in a run.
    let agree = |bits: &[Option<Depth>], f: &FrameObs| {
        bits.iter()
            .zip(&f.depth)
            .all(|(x, y)| x.is_none() || y.is_none() || x == y)
    };
    // A step into or out of a drawing: frames apart by clearly more than the noise (or with
    // nothing to compare).
    let step = |a: &FrameObs, b: &FrameObs| {
        difference(a, b).is_none_or(|(d, count)| count == 0 || d >= HOLD_STEP * limit)
    };
    let mut runs = Vec::new();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        // The bits set so far in the run (copied once it grows).
        let mut bits: Option<Vec<Option<Depth>>> = None;
        if limit > 0.0 && limit.is_finite() {
            while end < n
                && same(&frames[start], &frames[end])
                && (end - 1 == start || same(&frames[end - 1], &frames[end]))
                && agree(
                    bits.as_deref().unwrap_or(&frames[start].depth),
                    &frames[end],
                )
            {
                let bits = bits.get_or_insert_with(|| frames[start].depth.clone());
                for (b, d) in bits.iter_mut().zip(&frames[end].depth) {
                    *b = b.or(*d);
                }
                end += 1;
            }
        }
        let held = end - start > 1
            && (start == 0 || step(&frames[start - 1], &frames[start]))
            && (end == n || step(&frames[end - 1], &frames[end]));
        if held {
            runs.push((start, end));
        } else {
            runs.extend((start..end).map(|f| (f, f + 1)));
        }
        start = end;
    }
    runs
}

/// The mean squared difference of two frames' clicks (pixels squared) over the joints clicked in
/// both, and their number; `None` when a difference is not a number.
fn difference(a: &FrameObs, b: &FrameObs) -> Option<(f64, usize)> {
    let (mut sum, mut count) = (0.0, 0usize);
    for (p, q) in a.points.iter().zip(&b.points) {
        if let (Some(p), Some(q)) = (p, q) {
            let d = (*p - *q).length_squared();
            if !d.is_finite() {
                return None;
            }
            sum += d;
            count += 1;
        }
    }
    Some((if count > 0 { sum / count as f64 } else { 0.0 }, count))
}

/// One frame per run: each joint's clicks averaged over the frames of the run that have it (a
/// click that is not a number left out), each joint's bit the first the user set in the run.
pub fn merge(frames: &[FrameObs], runs: &[(usize, usize)], joints: usize) -> Vec<FrameObs> {
    // Runs are independent: two threads share a long shot.
    map_chunks(runs.len(), runs.len() * joints >= 4000, |k| {
        let (a, b) = runs[k];
        let f = &frames[a];
        // A frame on its own is its own mean (when it has a click or none for every joint and
        // every click is a number).
        if b == a + 1
            && f.points.len() == joints
            && f.depth.len() == joints
            && f.points.iter().flatten().all(|p| p.is_finite())
        {
            return f.clone();
        }
        let mut o = FrameObs::empty(joints);
        for j in 0..joints {
            let (mut sum, mut count) = (DVec2::ZERO, 0usize);
            for p in frames[a..b]
                .iter()
                .filter_map(|f| f.points.get(j).copied().flatten())
                .filter(|p| p.is_finite())
            {
                sum += p;
                count += 1;
            }
            if count > 0 {
                o.points[j] = Some(sum / count as f64);
            }
            o.depth[j] = frames[a..b]
                .iter()
                .find_map(|f| f.depth.get(j).copied().flatten());
        }
        o
    })
}

/// The time of each run: the mean of its first and last frames' (the frame's index when `times`
/// has none).
pub fn merge_times(times: &[f64], runs: &[(usize, usize)]) -> Vec<f64> {
    let at = |f: usize| times.get(f).copied().unwrap_or(f as f64);
    runs.iter()
        .map(|&(a, b)| 0.5 * (at(a) + at(b - 1)))
        .collect()
}

/// The solution of the merged frames given to every frame of each run. A bit the user did not
/// set on a frame is proposed there, even when the user set it on another frame of the drawing.
pub fn expand(merged: ShotSolution, runs: &[(usize, usize)], frames: &[FrameObs]) -> ShotSolution {
    let n = runs.last().map_or(0, |r| r.1);
    let mut out = ShotSolution {
        poses: Vec::with_capacity(n),
        bits: Vec::with_capacity(n),
        proposed: Vec::with_capacity(n),
        root_z: Vec::with_capacity(n),
        doubt: Vec::with_capacity(if merged.doubt.is_empty() { 0 } else { n }),
    };
    let mut doubts = merged.doubt.into_iter();
    let rows = merged
        .poses
        .into_iter()
        .zip(merged.bits)
        .zip(merged.proposed)
        .zip(merged.root_z);
    for ((((pose, bits), proposed), root_z), &(a, b)) in rows.zip(runs) {
        let doubt = doubts.next();
        if b == a + 1 {
            // A frame on its own keeps its row: the merged frame is that frame.
            out.poses.push(pose);
            out.bits.push(bits);
            out.proposed.push(proposed);
            out.root_z.push(root_z);
            out.doubt.extend(doubt);
            continue;
        }
        for frame in &frames[a..b] {
            out.poses.push(pose.clone());
            out.bits.push(bits.clone());
            out.proposed.push(
                (0..bits.len())
                    .map(|j| {
                        let set = |f: &FrameObs| f.depth.get(j).copied().flatten().is_some();
                        !set(frame) && (proposed[j] || frames[a..b].iter().any(set))
                    })
                    .collect(),
            );
            out.root_z.push(root_z);
            if let Some(d) = &doubt {
                out.doubt.push(d.clone());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(points: &[(f64, f64)]) -> FrameObs {
        FrameObs {
            points: points
                .iter()
                .map(|&(x, y)| Some(DVec2::new(x, y)))
                .collect(),
            depth: vec![None; points.len()],
        }
    }

    #[test]
    fn a_drawing_clicked_twice_within_the_noise_is_one_run() {
        let a = [(0.0, 0.0), (10.0, 0.0), (20.0, 5.0), (30.0, 5.0)];
        let moved = [(5.0, 0.0), (15.0, 0.0), (25.0, 5.0), (35.0, 5.0)];
        let jitter = |p: &[(f64, f64)], e: f64| -> Vec<(f64, f64)> {
            p.iter().map(|&(x, y)| (x + e, y - e)).collect()
        };
        let frames = vec![
            frame(&a),
            frame(&jitter(&a, 0.5)),
            frame(&moved),
            frame(&jitter(&moved, -0.4)),
            frame(&jitter(&moved, 0.3)),
        ];
        assert_eq!(held_runs(&frames, 1.0), vec![(0, 2), (2, 5)]);
        // Without noise nothing is held, even a drawing shown twice.
        assert_eq!(held_runs(&frames, 0.0).len(), 5);
        // Much less noise: the jitter is motion.
        assert_eq!(held_runs(&frames, 0.1).len(), 5);
    }

    #[test]
    fn a_slow_drift_is_not_one_drawing() {
        // Each frame 0.8 px on from the last (well within the noise), 8 px over ten frames: no
        // frame is one drawing with the next, as no step leads into or out of them.
        let frames: Vec<FrameObs> = (0..10)
            .map(|f| {
                let x = 0.8 * f as f64;
                frame(&[(x, 0.0), (x + 10.0, 0.0), (x + 20.0, 0.0)])
            })
            .collect();
        assert_eq!(held_runs(&frames, 1.0).len(), 10);
    }

    #[test]
    fn frames_with_different_bits_are_different_drawings() {
        let mut frames = vec![frame(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]); 2];
        frames[0].depth[1] = Some(Depth::Near);
        frames[1].depth[1] = Some(Depth::Far);
        assert_eq!(held_runs(&frames, 1.0), vec![(0, 1), (1, 2)]);
        frames[1].depth[1] = None;
        assert_eq!(held_runs(&frames, 1.0), vec![(0, 2)]);
        // Bits that disagree two frames apart, neither on the run's first frame, then a step.
        let mut frames = vec![frame(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]); 4];
        frames[1].depth[1] = Some(Depth::Near);
        frames[3].depth[1] = Some(Depth::Far);
        frames.push(frame(&[(9.0, 0.0), (10.0, 0.0), (11.0, 0.0)]));
        assert_eq!(held_runs(&frames, 1.0).len(), 5);
        frames[3].depth[1] = Some(Depth::Near);
        assert_eq!(held_runs(&frames, 1.0), vec![(0, 4), (4, 5)]);
    }

    #[test]
    fn each_frame_of_a_drawing_gets_its_answer_and_only_its_own_bits_are_the_users() {
        use crate::solve::FramePose;
        let pose = |x: f64| FramePose {
            joints: vec![Some(glam::DVec3::new(x, 0.0, 0.0)); 2],
            clamped: Vec::new(),
        };
        let merged = ShotSolution {
            poses: vec![pose(1.0), pose(2.0)],
            bits: vec![vec![Depth::Near, Depth::Far]; 2],
            proposed: vec![vec![false, false], vec![false, true]],
            root_z: vec![0.5, 0.25],
            doubt: vec![vec![f64::INFINITY, 1.0], vec![f64::INFINITY, 2.0]],
        };
        let mut frames = vec![frame(&[(0.0, 0.0), (1.0, 0.0)]); 3];
        frames[0].depth = vec![Some(Depth::Near), Some(Depth::Far)];
        frames[1].depth = vec![Some(Depth::Near), None];
        let out = expand(merged, &[(0, 2), (2, 3)], &frames);
        assert_eq!(out.poses, vec![pose(1.0), pose(1.0), pose(2.0)]);
        assert_eq!(out.root_z, vec![0.5, 0.5, 0.25]);
        assert_eq!(out.bits[1], vec![Depth::Near, Depth::Far]);
        // Frame 1's far bit came from frame 0: proposed there. A drawing of one frame keeps
        // what the solve said.
        assert_eq!(
            out.proposed,
            vec![vec![false, false], vec![false, true], vec![false, true]]
        );
        assert_eq!(out.doubt[1], vec![f64::INFINITY, 1.0]);
    }

    #[test]
    fn a_merged_frame_is_the_mean_of_its_clicks_and_keeps_the_users_bit() {
        let mut frames = vec![
            frame(&[(0.0, 0.0), (10.0, 2.0)]),
            frame(&[(1.0, 0.0), (11.0, 4.0)]),
        ];
        frames[1].points[0] = None;
        frames[1].depth[1] = Some(Depth::Far);
        let m = merge(&frames, &[(0, 2)], 2);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].points[0], Some(DVec2::new(0.0, 0.0)));
        assert_eq!(m[0].points[1], Some(DVec2::new(10.5, 3.0)));
        assert_eq!(m[0].depth, vec![None, Some(Depth::Far)]);
        assert_eq!(merge_times(&[0.0, 0.5], &[(0, 2)]), vec![0.25]);
    }
}
