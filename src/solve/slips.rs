//! Slips: a click far off its joint's track for one frame, as when the animator's click lands
//! on a neighbouring line of the drawing. Under the smoothing's least squares one such click
//! drags its neighbours in time, and near the picture plane it can turn a bone's near/far
//! reading for the rest of the shot; left out and bridged like a joint left unclicked
//! ([`super::pipeline::bridge_gaps`]) it costs nothing.
//!
//! Each joint's track is taken relative to the root's (the body's travel, a jump, is no slip),
//! and a click off by `S` for one frame puts `6 S` into the fourth difference of its track at
//! that frame (`-4 S` at the frames beside it, `S` two away), where smooth motion at animation
//! frame rates puts little and the click noise `sqrt(70)` times its own. Motion can put as much
//! there too, so a slip must also:
//! - move its joint alone: a sudden stop (a punch landing, a foot planted) stops the joints
//!   beside it in the skeleton too, and their tracks kick the same way;
//! - leave the track and come back: a sudden turn or stop is on the straight line of the two
//!   frames before it and on that of the two after it, a slip is off both by the same;
//! - go further than the joint moves in a frame there: on a fast sweep a slip is lost in the
//!   motion, and a fast sweep's sampling is what most looks like one.
//!
//! A slip of the root's moves every other joint's track at once: the root slipped where most of
//! them kick alike.

use glam::DVec2;

use super::smooth::fourth_difference;
use super::temporal::click;
use super::FrameObs;
use crate::skeleton::Skeleton;

/// How far above the click noise a track's fourth difference must be for a slip: this many of
/// its standard deviations (`sqrt(70)` times the noise per coordinate). Noise alone reaches it
/// once in some 270 000 frames of a joint.
pub const SLIP_SIGMAS: f64 = 5.0;

/// A slip moves its own joint only: every joint beside it in the skeleton (its parent and its
/// children, where clicked; not the root) has a fourth difference whose part along the joint's
/// is under this share of it, either way.
pub const ALONE: f64 = 0.35;

/// A slip leaves the track and comes back: the click is off the straight line of the two frames
/// before it, and of the two after it, by at least this share of the slip the fourth difference
/// says (a sudden turn or stop is on both lines, a slip `S` is `S` off each).
pub const RETURNS: f64 = 0.5;

/// How near each other a slip's two offsets from those lines are: their difference is under
/// this share of their summed lengths (a slip is the same click off both).
pub const AGREE: f64 = 0.5;

/// The least click noise (pixels per coordinate) the test assumes: clicks fitted to the pixel
/// are not exact, and the motion's own fine detail is not a slip.
pub const MIN_NOISE_PX: f64 = 0.5;

/// Of the joints' kicks where the root slipped, at least this share is the root's kick (within
/// half of it): a slip of the root's moves every other joint's track, relative to it, at once.
pub const ROOT_SHARE: f64 = 0.75;

/// The clicks of `frames` that look like slips for click noise `noise_px` (pixels per
/// coordinate), as (frame, joint), in frame order. Only frames with two clicked frames of the
/// joint on each side are looked at.
pub fn find_slips(skeleton: &Skeleton, frames: &[FrameObs], noise_px: f64) -> Vec<(usize, usize)> {
    let (nf, nj) = (frames.len(), skeleton.len());
    if nf < 5 || nj < 2 || !noise_px.is_finite() {
        return Vec::new();
    }
    // Every joint's track relative to the root's (the body's travel, a jump, is no slip), not a
    // number where either is not clicked.
    let gone = DVec2::splat(f64::NAN);
    let clicked = |f: usize, j: usize| click(&frames[f], j).unwrap_or(gone);
    let rel = |f: usize, j: usize| clicked(f, j) - clicked(f, 0);
    let at = |f: usize, j: usize| Some(rel(f, j)).filter(|p| p.is_finite());
    // The fourth difference of joint j's track centred on frame f (not a number unless its five
    // frames are clicked; none at the first two frames and the last two).
    let kick_at = |f: usize, j: usize| {
        if f < 2 || f + 2 >= nf {
            return gone;
        }
        fourth_difference(&[f - 2, f - 1, f, f + 1, f + 2].map(|g| rel(g, j)))
    };
    // A track relative to the root has the noise of two clicks.
    let threshold =
        SLIP_SIGMAS * 70f64.sqrt() * noise_px.max(MIN_NOISE_PX) * std::f64::consts::SQRT_2;
    let (big, half) = (threshold * threshold, 0.25 * threshold * threshold);
    // The joints whose kick is over the threshold; per frame, how many joints kick at all, and at
    // least half as much. Five frames' tracks at a time (a shot's worth of them costs more to
    // allocate, page by page, than to work out).
    let mut window = vec![gone; 5 * nj];
    for f in 0..4 {
        for j in 1..nj {
            window[(f + 1) * nj + j] = rel(f, j);
        }
    }
    let mut over = Vec::new();
    let mut counts = vec![(0usize, 0usize); nf];
    for (f, count) in counts.iter_mut().enumerate().take(nf - 2).skip(2) {
        window.copy_within(nj.., 0);
        for j in 1..nj {
            window[4 * nj + j] = rel(f + 2, j);
        }
        for j in 1..nj {
            let v = fourth_difference(&[0, 1, 2, 3, 4].map(|k| window[k * nj + j]));
            let l2 = v.length_squared();
            if l2.is_finite() {
                count.0 += 1;
                if l2 > half {
                    count.1 += 1;
                    if l2 > big {
                        over.push((f, j));
                    }
                }
            }
        }
    }
    // The root's own: a slip of its moves every other track by the same, the other way; its
    // kick is the other joints' median one (coordinate by coordinate), turned round. Worked out
    // only where most of them kick at least half as much as a slip would (a root's slip shows
    // so: see below).
    let row = |f: usize| {
        (1..nj)
            .map(move |j| kick_at(f, j))
            .filter(|v| v.is_finite())
    };
    let root_kick = |f: usize| -> Option<DVec2> {
        let (n, halfway) = *counts.get(f)?;
        if n < 3 || (halfway as f64) < ROOT_SHARE * n as f64 {
            return None;
        }
        let (mut xs, mut ys): (Vec<f64>, Vec<f64>) = row(f).map(|v| (-v.x, -v.y)).unzip();
        Some(DVec2::new(median(&mut xs), median(&mut ys)))
    };
    let kick = |f: usize, j: usize| -> Option<DVec2> {
        if j == 0 {
            root_kick(f)
        } else {
            Some(kick_at(f, j)).filter(|v| v.is_finite())
        }
    };
    // The root's kicks over the threshold, then the other joints', frame by frame.
    let mut candidates: Vec<(usize, usize)> = (2..nf - 2)
        .filter(|&f| root_kick(f).is_some_and(|v| v.length_squared() > big))
        .map(|f| (f, 0))
        .collect();
    candidates.extend(over);
    candidates.sort_unstable();
    let mut beside: Vec<Vec<usize>> = vec![Vec::new(); nj];
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            beside[j].push(p);
            beside[p].push(j);
        }
    }
    let mut out = Vec::new();
    for (f, j) in candidates {
        let (Some(v), near) = (kick(f, j), &beside[j]) else {
            continue;
        };
        let q = v.length();
        // The peak of the pattern, not its side lobes (-4 S beside it).
        let peak = [f - 1, f + 1]
            .iter()
            .all(|&g| kick(g, j).is_none_or(|k| k.length() <= q));
        if !peak {
            continue;
        }
        let slip = if j == 0 {
            let shared = row(f).filter(|&w| (w + v).length() < 0.5 * q).count();
            shared as f64 >= ROOT_SHARE * row(f).count() as f64
        } else {
            // Alone: no joint beside it kicks along with it (the root's kick is in every
            // track, so not its).
            let alone = near
                .iter()
                .all(|&k| k == 0 || kick(f, k).is_none_or(|w| w.dot(v).abs() < ALONE * q * q));
            // Off the lines the frames on either side were on (a sudden turn or stop is on
            // both, a slip S is S off each).
            let off = |a: usize, b: usize| Some(at(f, j)? - (2.0 * at(a, j)? - at(b, j)?));
            let returns = match (off(f - 1, f - 2), off(f + 1, f + 2)) {
                (Some(l), Some(r)) => {
                    let least = RETURNS * q / 6.0;
                    l.length() > least
                        && r.length() > least
                        && (l - r).length() < AGREE * (l.length() + r.length())
                }
                _ => false,
            };
            // Further than the joint goes in a frame there (a slip on a fast sweep is lost
            // in it).
            let beyond = match (at(f - 2, j), at(f + 2, j)) {
                (Some(a), Some(b)) => q / 6.0 > (b - a).length() / 4.0,
                _ => false,
            };
            alone && returns && beyond
        };
        if slip {
            out.push((f, j));
        }
    }
    out
}

/// The median of `v` (reordered), which is not empty.
fn median(v: &mut [f64]) -> f64 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// `frames` with the clicks of `slips` left out (their bits kept).
pub fn without(frames: &[FrameObs], slips: &[(usize, usize)]) -> Vec<FrameObs> {
    let mut out = frames.to_vec();
    for &(f, j) in slips {
        if let Some(p) = out.get_mut(f).and_then(|o| o.points.get_mut(j)) {
            *p = None;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// A chain root - a - b - c along x.
    fn chain() -> Skeleton {
        let rows: Vec<(String, Option<String>, DVec3)> = [
            ("root", None),
            ("a", Some("root")),
            ("b", Some("a")),
            ("c", Some("b")),
        ]
        .iter()
        .map(|&(n, p)| (n.to_string(), p.map(str::to_string), DVec3::X))
        .collect();
        Skeleton::from_tree("chain", &rows).unwrap()
    }

    /// 40 frames of the chain's clicks, joint `j` at frame `f` at `pos(f, j)`.
    fn clicks(pos: impl Fn(usize, usize) -> DVec2) -> Vec<FrameObs> {
        (0..40)
            .map(|f| FrameObs {
                points: (0..4).map(|j| Some(pos(f, j))).collect(),
                depth: vec![None; 4],
            })
            .collect()
    }

    /// A faint deterministic jitter of about a third of a pixel.
    fn jitter(f: usize, j: usize) -> DVec2 {
        let h = |k: usize| ((f * 7919 + j * 104_729 + k * 31) % 97) as f64 / 97.0 - 0.5;
        DVec2::new(h(0), h(1)) * 0.7
    }

    #[test]
    fn a_click_off_its_track_for_a_frame_is_a_slip_and_the_motion_is_not() {
        let skel = chain();
        // The chain walks to the right, its tip swinging.
        let walk = |f: usize, j: usize| {
            let t = f as f64;
            let swing = if j == 3 { 30.0 * (t / 6.0).sin() } else { 0.0 };
            DVec2::new(3.0 * t + 100.0 * j as f64, swing) + jitter(f, j)
        };
        assert_eq!(find_slips(&skel, &clicks(walk), 1.0), vec![]);
        for (f, j) in [(10, 2), (20, 3), (30, 0)] {
            let off = clicks(|g, k| {
                walk(g, k)
                    + if (g, k) == (f, j) {
                        DVec2::new(8.0, 15.0)
                    } else {
                        DVec2::ZERO
                    }
            });
            assert_eq!(find_slips(&skel, &off, 1.0), vec![(f, j)], "joint {j}");
        }
        // A click off by about the noise is not told from it.
        let faint = clicks(|g, k| {
            walk(g, k)
                + if (g, k) == (10, 2) {
                    DVec2::new(3.0, 0.0)
                } else {
                    DVec2::ZERO
                }
        });
        assert_eq!(find_slips(&skel, &faint, 1.0), vec![]);
    }

    #[test]
    fn a_sudden_stop_or_turn_is_no_slip() {
        let skel = chain();
        // The chain's outer half sweeps 40 px a frame and stops dead at frame 20 (the joints
        // beside b stop with it); then the tip alone turns back sharply at frame 30.
        let pos = |f: usize, j: usize| {
            let t = f as f64;
            let sweep = if j >= 2 { 40.0 * t.min(20.0) } else { 0.0 };
            let turn = if j == 3 { 30.0 * (t - 30.0).abs() } else { 0.0 };
            DVec2::new(100.0 * j as f64, sweep + turn) + jitter(f, j)
        };
        // Both kick as a slip of 13 and 20 px would.
        let kick = |f: usize, j: usize| {
            let w: Vec<DVec2> = (f - 2..=f + 2).map(|g| pos(g, j) - pos(g, 0)).collect();
            fourth_difference(&w).length()
        };
        assert!(kick(20, 2) > 75.0 && kick(30, 3) > 115.0);
        assert_eq!(find_slips(&skel, &clicks(pos), 1.0), vec![]);
    }
}
