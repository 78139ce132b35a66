//! Which proposed near/far bit to ask the animator about: the one whose answer is likely to
//! change the most. The inference's margins ([`ShotSolution::doubt`]) say how sure each proposed
//! bit is; the cheapest other course flips a whole stretch of frames, all of it on one margin, and
//! one answer settles the stretch, so the stretches (a bone out of the picture plane on one side,
//! on one margin) are weighed whole: how likely the reading is wrong, from its margin, times how
//! much of the pose it would move. (Stretches joined across changes of margin, weighed by the
//! least, asked worse on the benchmark: ten seeds, 40 answers, 30.3 mm against 26.7, both with
//! the margin unit 0.4.) How much of the pose: the bone's depth over the stretch times the square
//! root of the number of joints it carries ([`CARRIED_POWER`]), not the number itself: a bit
//! answered near the root moves many joints, but weighing it by their number asked worse (the
//! chest's and spine's stretches first, before longer ones of the limbs).

use super::ShotSolution;
use crate::skeleton::Skeleton;

/// Below this share of its length (some 12 degrees out of the picture plane) a bone is in it:
/// its bit moves little, and an animator can hardly tell it. A spine segment of a figure seen a
/// little from above is out of the plane by less than 0.3 of its length, but a wrong bit there
/// moves the whole upper body: asked for down to 0.2 (against 0.3; accuracy benchmark, ten
/// seeds, 1 px, first-frame bits, before [`super::temporal::REST_PULL`]), 10 answers 32.2 mm
/// (32.0), 20 29.0 (29.5), 40 24.9 (25.9), 80 21.7 (24.2); four seeds, 160 answers 19.8
/// (23.8). Down to 0.15 (four seeds): 160 answers 19.2, but 40 answers 24.7 against 24.5.
pub const IN_PLANE: f64 = 0.2;

/// The margin at which a reading is wrong about half as often as a coin would be. Measured on
/// the accuracy benchmark (1 px, first-frame bits, seed 1, bones out of the plane, by tenths of
/// the margins): under 0.19 wrong 45 % of the time, 0.19-1.0 33 %, 1.0-2.6 5 %, 2.6-6.4 2 %,
/// above that under 1 %. Asking with 1.0 (ten seeds, 10 / 40 answers): 32.2 / 26.1 mm; with 0.4
/// 32.0 / 26.7, with 2.0 32.5 / 26.5.
pub const DOUBT_SCALE: f64 = 1.0;

/// The power of the number of joints a bone carries (itself and every joint below it) in a
/// stretch's stake. On the accuracy benchmark (1 px, first-frame bits, ten seeds; 10 / 20 / 40
/// / 80 answers): 1 31.6 / 28.5 / 24.4 / 21.4 mm, 0.5 31.1 / 27.4 / 23.9 / 21.1; four seeds,
/// 10 / 40 answers: 0 31.3 / 23.9, 0.3 31.3 / 23.6, 0.5 31.1 / 23.65, 0.7 31.25 / 23.7, 1.3 32.05
/// / 24.9. The held-out file of `docs/accuracy.md` (four seeds, 10 / 40 answers): 1 17.1 /
/// 14.4, 0.5 16.9 / 14.4.
pub const CARRIED_POWER: f64 = 0.5;

/// How likely a proposed bit with margin `d` is wrong (a fit to the benchmark's rates).
pub fn wrong_chance(d: f64) -> f64 {
    0.5 / (1.0 + (d / DOUBT_SCALE).powi(3))
}

/// A proposed bit worth asking about: a stretch of frames where a bone is proposed out of the
/// picture plane on one side, on one margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Doubtful {
    /// The stretch's frame where the bone is furthest out of the picture plane.
    pub frame: usize,
    pub joint: usize,
    /// How likely the stretch is read wrong, times the depth it carries (twice the bone's
    /// depth, summed over its frames; skeleton units) times the joints it carries to the power
    /// [`CARRIED_POWER`].
    pub stake: f64,
}

/// Every stretch of frames a bone is proposed out of the picture plane on one side and one
/// margin, the most worth asking about first: the likely wrongness times the depth it carries.
/// Empty without margins or a proposed bit out of the plane.
pub fn doubtful_bits(skel: &Skeleton, sol: &ShotSolution) -> Vec<Doubtful> {
    let nj = skel.len();
    let carried: Vec<f64> = (0..nj)
        .map(|j| (skel.carried_by(j) as f64).powf(CARRIED_POWER))
        .collect();
    let mut out = Vec::new();
    for (j, &below) in carried.iter().enumerate() {
        let Some(p) = skel.joints[j].parent else {
            continue;
        };
        let r = skel.bone_length(j);
        // The current stretch (the bone out of the plane on one side, proposed, on one margin):
        // its margin, the depth it carries, its frame furthest out, its side.
        let mut run: Option<(f64, f64, usize, f64, bool)> = None;
        let mut close = |run: &mut Option<(f64, f64, usize, f64, bool)>| {
            if let Some((d, mass, frame, _, _)) = run.take() {
                out.push(Doubtful {
                    frame,
                    joint: j,
                    stake: wrong_chance(d) * mass * below,
                });
            }
        };
        for (f, (row, pose)) in sol.doubt.iter().zip(&sol.poses).enumerate() {
            let d = row.get(j).copied().unwrap_or(f64::INFINITY);
            let z = match (pose.joints[j], pose.joints[p]) {
                (Some(a), Some(b)) => a.z - b.z,
                _ => 0.0,
            };
            let (dz, near) = (z.abs(), z > 0.0);
            if !d.is_finite() || dz <= IN_PLANE * r {
                close(&mut run);
                continue;
            }
            match &mut run {
                // One margin all along: the other course flips the stretch whole.
                Some((rd, mass, at, far, side))
                    if *side == near && (d - *rd).abs() <= 1e-6 * (1.0 + *rd) =>
                {
                    *mass += 2.0 * dz;
                    if dz > *far {
                        (*at, *far) = (f, dz);
                    }
                }
                _ => {
                    close(&mut run);
                    run = Some((d, 2.0 * dz, f, dz, near));
                }
            }
        }
        close(&mut run);
    }
    out.sort_by(|a, b| b.stake.total_cmp(&a.stake));
    out
}

/// The frame and joint to ask about first ([`doubtful_bits`]).
pub fn most_doubtful(skel: &Skeleton, sol: &ShotSolution) -> Option<(usize, usize)> {
    doubtful_bits(skel, sol).first().map(|d| (d.frame, d.joint))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::registry::load_skeleton;
    use crate::solve::FramePose;
    use glam::DVec3;

    /// `n` frames of the same pose: every bone out of the picture plane toward the camera by
    /// `out(j)` of its length.
    fn poses_out(skel: &Skeleton, n: usize, out: impl Fn(usize) -> f64) -> Vec<FramePose> {
        let rest = skel.rest_positions();
        let mut p = FramePose::absent(skel.len());
        p.joints[0] = Some(rest[0]);
        for j in 1..skel.len() {
            let par = skel.joints[j].parent.unwrap();
            let dz = DVec3::new(0.0, 0.0, out(j) * skel.bone_length(j));
            p.joints[j] = Some(p.joints[par].unwrap() + dz);
        }
        vec![p; n]
    }

    #[test]
    fn the_long_doubtful_stretch_of_a_limb_is_asked_before_a_short_one_or_a_sure_one() {
        let skel = load_skeleton("human").unwrap();
        let nj = skel.len();
        let n = 30;
        let knee = skel.index_of("LeftKnee").unwrap();
        let wrist = skel.index_of("LeftWrist").unwrap();
        let elbow = skel.index_of("LeftElbow").unwrap();
        // Every bone out of the plane by half its length.
        let poses = poses_out(&skel, n, |_| 0.5);
        let mut doubt = vec![vec![f64::INFINITY; nj]; n];
        // A sure knee; a wrist doubtful for 3 frames; an elbow (carrying the wrist) for 20.
        for (f, row) in doubt.iter_mut().enumerate() {
            row[knee] = 5.0;
            if (5..8).contains(&f) {
                row[wrist] = 0.01;
            }
            if (10..30).contains(&f) {
                row[elbow] = 0.05;
            }
        }
        let mut sol = ShotSolution {
            poses,
            doubt,
            ..Default::default()
        };
        let (f, j) = most_doubtful(&skel, &sol).unwrap();
        assert_eq!(j, elbow);
        assert!((10..30).contains(&f));
        // Answered (a user bit: infinite), the wrist is next; then the knee; then nothing.
        for row in sol.doubt.iter_mut() {
            row[elbow] = f64::INFINITY;
        }
        assert_eq!(most_doubtful(&skel, &sol).map(|x| x.1), Some(wrist));
        for row in sol.doubt.iter_mut() {
            row[wrist] = f64::INFINITY;
        }
        assert_eq!(most_doubtful(&skel, &sol).map(|x| x.1), Some(knee));
        for row in sol.doubt.iter_mut() {
            row[knee] = f64::INFINITY;
        }
        assert_eq!(most_doubtful(&skel, &sol), None);
        assert!(wrong_chance(0.0) == 0.5 && wrong_chance(5.0) < 0.01);
    }

    #[test]
    fn a_spine_segment_a_little_out_of_the_plane_is_asked_before_a_sure_limb() {
        // A figure seen a little from above: the chest's segment a quarter of its length out of
        // the picture plane and doubtful, carrying the whole upper body; every other bone half
        // its length out and sure. The segment is asked about; a flat one (a tenth) is not.
        let skel = load_skeleton("human").unwrap();
        let nj = skel.len();
        let chest = skel.index_of("Chest").unwrap();
        let sol = |out: f64| {
            let poses = poses_out(&skel, 20, |j| if j == chest { out } else { 0.5 });
            let mut doubt = vec![vec![5.0; nj]; 20];
            for row in &mut doubt {
                row[chest] = 0.05;
            }
            ShotSolution {
                poses,
                doubt,
                ..Default::default()
            }
        };
        assert_eq!(most_doubtful(&skel, &sol(0.25)).map(|x| x.1), Some(chest));
        assert_ne!(most_doubtful(&skel, &sol(0.1)).map(|x| x.1), Some(chest));
    }

    #[test]
    fn a_long_doubtful_stretch_of_an_arm_is_asked_before_a_short_one_of_the_chest() {
        // The chest's segment (carrying 10 joints) a quarter of its length out of the plane for
        // 20 frames, an upper arm (carrying 2) half its length out for 28: the arm's stretch
        // holds 3.6 times the chest's depth, less than the 5 times the joints the chest
        // carries, more than its square root.
        let skel = load_skeleton("human").unwrap();
        let nj = skel.len();
        let chest = skel.index_of("Chest").unwrap();
        let elbow = skel.index_of("LeftElbow").unwrap();
        let n = 30;
        let poses = poses_out(&skel, n, |j| if j == chest { 0.25 } else { 0.5 });
        let mut doubt = vec![vec![f64::INFINITY; nj]; n];
        for (f, row) in doubt.iter_mut().enumerate() {
            if f < 20 {
                row[chest] = 0.05;
            }
            if f < 28 {
                row[elbow] = 0.05;
            }
        }
        let sol = ShotSolution {
            poses,
            doubt,
            ..Default::default()
        };
        assert_eq!(most_doubtful(&skel, &sol).map(|x| x.1), Some(elbow));
    }
}
