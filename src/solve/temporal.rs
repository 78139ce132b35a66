//! The whole-shot temporal solve: near/far bits inferred over time, and a temporal estimate of
//! every bone's 3D vector under its fixed length that is robust to click noise.
//!
//! 1. every joint's click track relative to the root is smoothed over time with a
//!    second-difference penalty whose strength follows the click noise and that track's own
//!    motion (a Wiener-like ratio: noise power over motion power, so a fast smear is smoothed less
//!    than a slow drift, and exact clicks not at all); a bone's drawing is the difference of its
//!    two ends' smoothed tracks, so every click's noise enters once;
//! 2. per bone (the paper's unknowns are per bone, relative to the parent) and per run of frames
//!    where both its ends are clicked, the depth magnitude follows from the bone length (eq. 3)
//!    on the smoothed drawing;
//! 3. the signs are chosen by dynamic programming ([`super::infer`]), the user's bits hard, bones
//!    root to leaves (the cost includes the end joint's jerk given the parent's depth); bones
//!    leaving the same joint are rigid with each other and are chosen together
//!    ([`sibling_hints`]);
//! 4. the signed depth is smoothed too, each frame weighted by how well the drawing fixes it
//!    (a bone nearly parallel to the picture has an ill-defined depth: its neighbours decide);
//! 5. the 3D vector is scaled back to the bone's length;
//! 6. where the drawn vector between two contacts (the feet) is held, a leg bone's stretch read
//!    on the side that lets the depth between them wander is turned ([`super::contact`]).
//!
//! Strength 0 (no noise) is the paper's per-frame answer with the inferred bits
//! ([`super::solve_frame`]).

use std::sync::OnceLock;

use glam::{DMat3, DVec2, DVec3};

use super::depth_fit::fit_depths;
use super::frame::{bone_depth, clamp_report, pixel_delta_to_plane, solve_frame, Clamp, FramePose};
use super::infer::{infer, OrderWeights};
use super::par::{map_chunks_beside, run_graph, Beside};
use super::prior::{
    crossing_cost, feet, frame_rotation, hinges, pair_misfit, reading_cos, rest_dir, rest_frames,
    rigid_pair, trunk_bones, trunk_cost, wrong_side_cost, FeetForward, Handedness, Hinge,
    HingeTurn, Outward, Trunk,
};
use super::rigid;
use super::shot::{finish, ShotInput, ShotSolution};
use super::smooth::{
    fourth_difference, noise_of_samples, noise_stride, second_difference_power,
    second_difference_power_over, smooth_pair,
};
use super::upright::upright;
use super::Depth;
use crate::skeleton::Skeleton;

/// Default multiplier of the 2D smoothing strength of the solve. With the motion measured over
/// one frame it was 1.5, tuned for the near/far inference, which liked its drawings smoother
/// than the pose did (upright views, 14 December, ten seeds, first-frame bits at 1 px: 0.6 65.5
/// mm, 1.0 65.9, 1.5 63.7, 2.0 64.3, 3.0 64.2; with every bit, three seeds: 0.6 13.12, 1.0 13.24,
/// 1.5 13.39). Measured over two frames ([`motion_power`]; ten seeds, 1 px, first-frame bits /
/// every bit): 0.4 37.8 / 12.4 mm, 0.5 37.2 / 12.35, 0.7 37.8 / 12.4, 1.0 38.4 / 12.4, 1.5
/// 38.45 / 12.5; on the held-out file of `docs/accuracy.md` 0.5 32.1 mm, 0.6 32.9, 0.7 31.1.
pub const DEFAULT_XY_GAIN: f64 = 0.6;
/// The 2D smoothing strength the scale estimate works on (stronger smoothing lowers the
/// drawn lengths' peaks, and the estimate with them: 3.8 % off at 2 px with 1.0, 1.3 % with 0.3).
pub const SCALE_XY_GAIN: f64 = 0.3;
/// Default multiplier of the depth smoothing strength (the click noise over the bone's own
/// motion; on the accuracy benchmark at 1 px with every bit, three seeds, the depth fit run to
/// convergence: 0.1 13.39 mm, 0.2 13.11, 0.3 13.06, 0.5 13.15).
pub const DEFAULT_Z_GAIN: f64 = 0.3;

/// Steps of a run's depth fit ([`fit_depths`]): at 1 px with every bit, three seeds, 2 steps
/// 13.24 mm, 3 13.20, 4 13.19 (seed 1: 1 step 13.24, 2 12.99); a step after the first costs a
/// gradient and a solve.
pub const DEPTH_FIT_STEPS: usize = 2;

/// Default share of the bone's own depth (against its end joint's) in the near/far cost.
pub const DEFAULT_OWN_WEIGHT: f64 = 0.7;

/// Tuning of the temporal solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemporalParams {
    /// Click noise to assume, pixels (standard deviation per coordinate). 0: no smoothing.
    pub noise_px: f64,
    /// Multiplies the strength of the 2D smoothing.
    pub xy_gain: f64,
    /// Multiplies the strength of the depth smoothing.
    pub z_gain: f64,
    /// In the near/far inference, the share of the bone's own jerk in the cost (the rest is the
    /// jerk of its end joint relative to the root).
    pub own_weight: f64,
    /// Also work out how sure each proposed bit is ([`ShotSolution::doubt`]).
    pub margins: bool,
}

impl TemporalParams {
    pub fn new(noise_px: f64) -> TemporalParams {
        TemporalParams {
            noise_px,
            xy_gain: DEFAULT_XY_GAIN,
            z_gain: DEFAULT_Z_GAIN,
            own_weight: DEFAULT_OWN_WEIGHT,
            margins: false,
        }
    }
}

pub(crate) fn click(obs: &super::FrameObs, j: usize) -> Option<DVec2> {
    obs.points
        .get(j)
        .copied()
        .flatten()
        .filter(|p| p.is_finite())
}

/// Maximal runs `[start, end)` of frames where `ok(f)` holds.
fn runs(n: usize, ok: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut f = 0;
    while f < n {
        if !ok(f) {
            f += 1;
            continue;
        }
        let s = f;
        while f < n && ok(f) {
            f += 1;
        }
        out.push((s, f));
    }
    out
}

/// Joint `j`'s clicks relative to the root's, per frame (where both are clicked).
fn relative_track(frames: &[super::FrameObs], j: usize) -> Vec<Option<DVec2>> {
    frames
        .iter()
        .map(|o| Some(click(o, j)? - click(o, 0)?))
        .collect()
}

/// The click noise of a shot, pixels per coordinate, estimated from every joint's track relative
/// to the root (the body's own travel, a jump, a fall, is not noise; the relative tracks of the
/// trunk move slowly).
pub fn shot_noise(skeleton: &Skeleton, frames: &[super::FrameObs]) -> f64 {
    // Each joint's runs of at least five frames clicked with the root, an x and a y series each
    // ([`super::smooth::estimate_noise`]'s samples). The tracks of every joint but the root, read
    // frame by frame, one after another: not a number where the joint or the root is not
    // clicked (a difference of two clicks that are numbers never is one).
    let nf = frames.len();
    let nk = skeleton.len().saturating_sub(1);
    let mut tracks = vec![DVec2::NAN; nk * nf];
    for (f, o) in frames.iter().enumerate() {
        let Some(root) = click(o, 0) else {
            continue;
        };
        for k in 0..nk {
            if let Some(p) = click(o, k + 1) {
                tracks[k * nf + f] = p - root;
            }
        }
    }
    let track = |k: usize| &tracks[k * nf..(k + 1) * nf];
    let series: Vec<(usize, usize, usize)> = (0..nk)
        .flat_map(|k| {
            runs(nf, |f| !track(k)[f].x.is_nan())
                .into_iter()
                .filter(|(s, e)| e - s >= 5)
                .map(move |(s, e)| (k, s, e))
        })
        .collect();
    let total: usize = series.iter().map(|&(_, s, e)| 2 * (e - s - 4)).sum();
    let stride = noise_stride(total);
    // Their lower quartile does not depend on their order: both coordinates of a window at once.
    let mut samples = Vec::with_capacity(total / stride + 2 * series.len());
    for &(k, s, e) in &series {
        let at = track(k);
        for w in (s..e - 4).step_by(stride) {
            let d = fourth_difference(&at[w..w + 5]);
            samples.push(d.x.abs());
            samples.push(d.y.abs());
        }
    }
    // A relative track carries the noise of two clicks.
    noise_of_samples(samples) / std::f64::consts::SQRT_2
}

/// How a series' own motion is measured, for the strength of its smoothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Motion {
    /// The pose's tracks and bones: [`motion_power`].
    Pose,
    /// The scale estimate's tracks and bounds: [`motion_power_one_frame`], on which the bound's
    /// noise correction was tuned ([`SCALE_XY_GAIN`], [`super::robust`]). With the pose's
    /// measure the worst scale error over ten seeds of the accuracy benchmark went from 0.94 %
    /// to 1.8 % at 1 px (its tracks), and to 15 % at 2 px (its bounds as well).
    Scale,
}

/// Strength of the second-difference penalty for a 2D series with noise variance `noise_var`
/// per coordinate: noise power over the motion's own second-difference power.
pub(crate) fn strength(xs: &[f64], ys: &[f64], noise_var: f64, gain: f64, motion: Motion) -> f64 {
    let power = match motion {
        Motion::Pose => motion_power(xs, ys, noise_var),
        Motion::Scale => motion_power_one_frame(xs, ys, noise_var),
    };
    strength_of(power, xs.len(), noise_var, gain)
}

/// The second-difference power per coordinate of a 2D series' own motion, from second
/// differences over two frames (`y[f] - 2 y[f + 2] + y[f + 4]`): on smooth motion these are 16
/// times those over one frame, while white noise adds the same `6 noise_var` to both. Over one
/// frame a slow track's motion is a small part of what is measured, the difference of two near
/// numbers: a noise estimate a little high left nothing of it, and the strength went to its cap
/// (the track smoothed flat). At 1 px on the accuracy benchmark (seed 1, every bit), assuming
/// 1.2 px (`--smoothing 1.2`): 18.75 mm over one frame, 12.8 over two (12.7 and 12.2 assuming 1
/// px). Ten seeds, default solve, against one frame (with [`DEFAULT_XY_GAIN`] 1.5 then): every
/// bit 13.4 to 12.4 mm, first-frame bits 39.1 to 37.45, the scale estimated 41.8 to 39.8, 2 px
/// every bit 21.2 to 18.8, first-frame bits 54.5 to 50.2. Choosing each series' strength by
/// Stein's unbiased risk estimate instead (a search, some 60 solves a series: far too slow for a
/// live solve) did no better (every bit 12.3 mm). Divided by 16, kept above a fiftieth of the
/// noise variance; a series of under five frames is measured over one frame.
///
/// But two frames are blind to a drawing held for two (animation on twos): the steps between
/// drawings are motion one frame sees and two frames do not, and smoothed as noise they blur
/// the timing. So where one frame measures more motion than two, by more than three standard
/// errors of its own noise ([`ONE_FRAME_SIGMAS`]), its measure is taken. Six seeds, every bit /
/// first-frame bits (`bench-accuracy --hold N`): on ones 12.4 / 37.7 mm with two frames alone,
/// 12.45 / 37.8 with this; on twos 19.2 / 50.2 and 16.0 / 45.6 (over one frame 16.7 / 45.1); on
/// threes 18.6 / 45.0 and 16.7 / 50.0 (17.4 / 47.1). Taking the larger of the two whatever their
/// noise: on ones 12.7 / 38.2.
pub(crate) fn motion_power(xs: &[f64], ys: &[f64], noise_var: f64) -> f64 {
    motion_power_given_one(motion_power_one_frame(xs, ys, noise_var), xs, ys, noise_var)
}

/// [`motion_power`] where [`motion_power_one_frame`] is `one`.
fn motion_power_given_one(one: f64, xs: &[f64], ys: &[f64], noise_var: f64) -> f64 {
    if xs.len() < 5 {
        return one;
    }
    let raw = 0.5 * (second_difference_power_over(xs, 2) + second_difference_power_over(ys, 2));
    let two = ((raw - 6.0 * noise_var) / 16.0).max(0.02 * noise_var);
    // The one-frame measure's mean of squared second differences of white noise (variance
    // 6 noise_var each, neighbours correlated -2/3 and 1/6: 1.94 times the independent
    // variance), over x and y.
    let se = 6.0 * noise_var * (1.94 / (xs.len() - 2) as f64).sqrt();
    if one - two > ONE_FRAME_SIGMAS * se {
        one
    } else {
        two
    }
}

/// How many standard errors of its noise the one-frame measure must exceed the two-frame one
/// by for [`motion_power`] to take it.
pub const ONE_FRAME_SIGMAS: f64 = 3.0;

/// [`motion_power`] from second differences over one frame.
pub(crate) fn motion_power_one_frame(xs: &[f64], ys: &[f64], noise_var: f64) -> f64 {
    let raw = 0.5 * (second_difference_power(xs) + second_difference_power(ys));
    (raw - 6.0 * noise_var).max(0.02 * noise_var)
}

/// [`strength`] of a series of `n` frames whose [`motion_power`] is `motion`.
fn strength_of(motion: f64, n: usize, noise_var: f64, gain: f64) -> f64 {
    if noise_var <= 0.0 || n < 3 {
        return 0.0;
    }
    gain * noise_var / motion
}

/// Variance of the smoother's output on white noise, relative to the noise's own:
/// the mean of |H|^2 over frequencies, H = 1 / (1 + lambda (2 - 2 cos w)^2).
pub fn variance_ratio(lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 1.0;
    }
    const N: usize = 128;
    // The frequencies' 2 - 2 cos w, worked out once (the cosines cost more than the rest).
    static C: OnceLock<[f64; N]> = OnceLock::new();
    let cs = C.get_or_init(|| {
        std::array::from_fn(|i| {
            let w = std::f64::consts::PI * (i as f64 + 0.5) / N as f64;
            2.0 - 2.0 * w.cos()
        })
    });
    let mut s = 0.0;
    for &c in cs {
        let h = 1.0 / (1.0 + lambda * c * c);
        s += h * h;
    }
    s / N as f64
}

/// The default bit of a bone with nothing else to go on: the side of its rest offset.
fn rest_bit(skeleton: &Skeleton, j: usize) -> Depth {
    Depth::from_dz(skeleton.joints[j].offset.z)
}

/// Every joint's track relative to the root (pixels), smoothed over each run of frames where it
/// and the root are clicked, and per joint the strength used (the last run's). The root's is 0.
#[derive(Debug, Clone, Default)]
pub struct Tracks {
    /// Per joint and frame.
    pub rel: Vec<Vec<Option<DVec2>>>,
    /// Per joint.
    pub lam: Vec<f64>,
}

/// Smooths every joint's root-relative track for click noise `noise_px`.
pub fn smoothed_tracks(
    skel: &Skeleton,
    frames: &[super::FrameObs],
    noise_px: f64,
    gain: f64,
) -> Tracks {
    let nf = frames.len();
    let nj = skel.len();
    let mut rel: Vec<Vec<Option<DVec2>>> = vec![vec![None; nf]; nj];
    let mut rel_lam = vec![0.0; nj];
    if nj == 0 {
        return Tracks { rel, lam: rel_lam };
    }
    rel[0] = root_track(frames);
    let smooth_joint = |j: usize, track: &mut Vec<Option<DVec2>>| -> f64 {
        let (t, lam) = smoothed_track(frames, j, noise_px, gain, Motion::Pose);
        *track = t;
        lam
    };
    // Joints are independent: two threads share them when the shot is long enough to pay.
    let half = nj / 2 + 1;
    let (lo, hi) = rel.split_at_mut(half.min(nj));
    let (lam_lo, lam_hi) = rel_lam.split_at_mut(half.min(nj));
    let work = |tracks: &mut [Vec<Option<DVec2>>], lams: &mut [f64], first: usize| {
        for (k, (t, l)) in tracks.iter_mut().zip(lams.iter_mut()).enumerate() {
            let j = first + k;
            if j > 0 {
                *l = smooth_joint(j, t);
            }
        }
    };
    if nf * nj >= 4000 {
        super::par::join(|| work(hi, lam_hi, half), || work(lo, lam_lo, 0));
    } else {
        work(lo, lam_lo, 0);
        work(hi, lam_hi, half);
    }
    Tracks { rel, lam: rel_lam }
}

/// The root's track of [`smoothed_tracks`]: zero where it is clicked.
pub(crate) fn root_track(frames: &[super::FrameObs]) -> Vec<Option<DVec2>> {
    frames
        .iter()
        .map(|o| click(o, 0).map(|_| DVec2::ZERO))
        .collect()
}

/// Joint `j`'s track of [`smoothed_tracks`] (not the root's), and the strength used.
pub(crate) fn smoothed_track(
    frames: &[super::FrameObs],
    j: usize,
    noise_px: f64,
    gain: f64,
    motion: Motion,
) -> (Vec<Option<DVec2>>, f64) {
    let [one] = smoothed_track_each(frames, j, noise_px, [(gain, motion)]);
    one
}

/// [`smoothed_track`] with each of `wants` (gain, motion), joint `j`'s clicks read and their
/// motion measured once.
pub(crate) fn smoothed_track_each<const K: usize>(
    frames: &[super::FrameObs],
    j: usize,
    noise_px: f64,
    wants: [(f64, Motion); K],
) -> [(Vec<Option<DVec2>>, f64); K] {
    let nf = frames.len();
    let noise_var = 2.0 * noise_px * noise_px;
    let mut out: [(Vec<Option<DVec2>>, f64); K] = std::array::from_fn(|_| (vec![None; nf], 0.0));
    let at = relative_track(frames, j);
    for (s, e) in runs(nf, |f| at[f].is_some()) {
        let mut xs: Vec<f64> = at[s..e].iter().flatten().map(|p| p.x).collect();
        let mut ys: Vec<f64> = at[s..e].iter().flatten().map(|p| p.y).collect();
        let (n, one) = (xs.len(), motion_power_one_frame(&xs, &ys, noise_var));
        for (k, ((track, used), &(gain, motion))) in out.iter_mut().zip(&wants).enumerate() {
            let power = match motion {
                Motion::Pose => motion_power_given_one(one, &xs, &ys, noise_var),
                Motion::Scale => one,
            };
            let lam = strength_of(power, n, noise_var, gain);
            // The last of them smooths the clicks themselves.
            let (mut sx, mut sy) = if k + 1 == K {
                (std::mem::take(&mut xs), std::mem::take(&mut ys))
            } else {
                (xs.clone(), ys.clone())
            };
            if lam > 0.0 {
                smooth_pair(&mut sx, &mut sy, lam);
            }
            *used = lam;
            for f in s..e {
                track[f] = Some(DVec2::new(sx[f - s], sy[f - s]));
            }
        }
    }
    out
}

/// The noise left in a smoothed click ([`smoothed_click`]; pixels, a typical value), from every
/// joint's strength.
pub(crate) fn smoothed_noise(noise_px: f64, lam: &[f64]) -> f64 {
    let mut ratios: Vec<f64> = lam.iter().skip(1).map(|&l| variance_ratio(l)).collect();
    ratios.sort_by(f64::total_cmp);
    let typical = ratios.get(ratios.len() / 2).copied().unwrap_or(1.0);
    noise_px * typical.sqrt()
}

/// A click with its joint's root-relative track smoothed, at frame `f`: the root's as clicked
/// (`track` None), another joint's from its smoothed root-relative `track`.
pub(crate) fn smoothed_click(
    frames: &[super::FrameObs],
    f: usize,
    track: Option<&[Option<DVec2>]>,
) -> Option<DVec2> {
    let root = click(&frames[f], 0);
    match track {
        None => root,
        Some(t) => Some(root? + t[f]?).filter(|p| p.is_finite()),
    }
}

/// Solves a shot over time. `params.noise_px <= 0` gives the per-frame answer with the inferred
/// bits.
pub fn solve_shot_temporal(input: &ShotInput, params: &TemporalParams) -> ShotSolution {
    let noise = if params.noise_px.is_finite() {
        params.noise_px.max(0.0)
    } else {
        0.0
    };
    let tracks = smoothed_tracks(input.skeleton, input.frames, noise, params.xy_gain);
    solve_shot_with_tracks(input, params, &tracks)
}

/// As [`solve_shot_temporal`], with the tracks already smoothed ([`smoothed_tracks`] with the
/// same noise and gain).
pub fn solve_shot_with_tracks(
    input: &ShotInput,
    params: &TemporalParams,
    tracks: &Tracks,
) -> ShotSolution {
    solve_shot_beside(input, params, tracks, || ()).0
}

/// [`solve_shot_with_tracks`], with `other` run among the solve's pieces (on a long shot, where a
/// thread is free: work the solve does not wait for).
pub(crate) fn solve_shot_beside<U: Send + Sync>(
    input: &ShotInput,
    params: &TemporalParams,
    tracks: &Tracks,
    other: impl FnOnce() -> U + Send,
) -> (ShotSolution, U) {
    // The priors read a standing pose when the skeleton's rest pose is not one.
    let standing = upright(input.skeleton);
    let input = &match &standing {
        Some(skeleton) => ShotInput { skeleton, ..*input },
        None => *input,
    };
    let skel = input.skeleton;
    let frames = input.frames;
    let nf = frames.len();
    let nj = skel.len();
    let noise = if params.noise_px.is_finite() {
        params.noise_px.max(0.0)
    } else {
        0.0
    };
    let span_px = input
        .scales
        .first()
        .map_or(f64::NAN, |sc| sc.pixels_per_unit * skel.rest_span());
    let gain = prior_gain(noise, span_px);
    // The pieces, each waiting for what it reads: every bone's drawing; the near/far hints of
    // each sibling group, on its members' drawings; the body frames, on their group's hints;
    // every bone, on its drawing, its group's hints, the body frames its priors read and its
    // parent (the joint term of the near/far cost, the upper bone of a hinge).
    let parent = |j: usize| skel.joints[j].parent.unwrap_or(0);
    let members: Vec<Vec<usize>> = (0..nj).map(|p| sibling_members(skel, p)).collect();
    let groups: Vec<usize> = (0..nj).filter(|&p| members[p].len() >= 2).collect();
    // The group a bone is a member of (its parent's, or through point joints an ancestor's).
    let mut group_of: Vec<Option<usize>> = vec![None; nj];
    for (g, &p) in groups.iter().enumerate() {
        for &c in &members[p] {
            group_of[c] = Some(g);
        }
    }
    let hinges = hinges(skel);
    let trunk = trunk_bones(skel, &hinges);
    // Per joint, the hinge whose upper bone ends there.
    let upper_of: Vec<Option<&Hinge>> = (0..nj)
        .map(|j| hinges.iter().find(|h| h.joint == j))
        .collect();
    // Per joint, the hinge whose lower bone ends there.
    let lower_of: Vec<Option<&Hinge>> = (0..nj)
        .map(|j| hinges.iter().find(|h| h.lower == j))
        .collect();
    // The hinge whose forward direction a bone's priors read: an upper bone's, and a forearm's
    // (an elbow's lower bone, a hinge without a knee's wedge).
    let front_hinge: Vec<Option<&Hinge>> = (0..nj)
        .map(|j| upper_of[j].or(lower_of[j].filter(|h| h.wedge.is_none())))
        .collect();
    // Neither an upper arm nor a forearm points far behind the body.
    let behind = |j: usize| front_hinge[j].is_some_and(|h| h.wedge.is_none());
    // A bone's peers for that prior: the body's other bones in the same place on their arm
    // (every upper arm for an upper arm, every forearm for a forearm).
    let behind_peers: Vec<Vec<usize>> = (0..nj)
        .map(|j| {
            let upper = upper_of[j].is_some();
            (1..nj)
                .filter(|&k| behind(j) && behind(k) && k != j && upper_of[k].is_some() == upper)
                .collect()
        })
        .collect();
    let body = BodyFrames::new(skel, &groups);
    let feet = feet(skel, &hinges);
    let rest_cands: Vec<Vec<usize>> = (0..nj).map(|j| rest_frames(skel, j)).collect();
    // A group's stiff members read the frames above it (never its own).
    let group_frames: Vec<Vec<usize>> = groups
        .iter()
        .map(|&p| {
            members[p]
                .first()
                .map_or(Vec::new(), |&c| rest_cands[c].clone())
        })
        .collect();
    // The body frames each bone's priors may read.
    let frames_read = |j: usize| -> Vec<usize> {
        let mut v = rest_cands[j].clone();
        for h in hinges.iter().filter(|h| h.lower == j || h.joint == j) {
            v.extend(&h.frames);
        }
        v
    };
    let pieces: Vec<Piece> = (1..nj)
        .map(Piece::Drawing)
        .chain((0..groups.len()).map(Piece::Group))
        .chain((0..body.joints.len()).map(Piece::Frame))
        .chain((1..nj).map(Piece::Bone))
        .chain((noise > 0.0).then_some(Piece::Root))
        .chain([Piece::Beside])
        .collect();
    let index = |piece: Piece| pieces.iter().position(|&q| q == piece);
    // The pieces of the body frames of these joints (those that have one).
    let frame_pieces = |joints: &[usize]| -> Vec<usize> {
        joints
            .iter()
            .filter_map(|&a| index(Piece::Frame(body.index(a)?)))
            .collect()
    };
    let deps: Vec<Vec<usize>> = pieces
        .iter()
        .map(|&piece| match piece {
            Piece::Drawing(_) | Piece::Root | Piece::Beside => Vec::new(),
            Piece::Group(g) => members[groups[g]]
                .iter()
                .chain(feet.iter())
                .filter_map(|&c| index(Piece::Drawing(c)))
                .chain(frame_pieces(&group_frames[g]))
                .collect(),
            Piece::Frame(k) => {
                let (a, b) = body.pairs[k];
                [
                    index(Piece::Group(body.groups[k])),
                    index(Piece::Drawing(a)),
                    index(Piece::Drawing(b)),
                ]
                .into_iter()
                .flatten()
                .collect()
            }
            Piece::Bone(j) => [
                index(Piece::Drawing(j)),
                upper_of[j].and_then(|h| index(Piece::Drawing(h.lower))),
                group_of[j].and_then(|g| index(Piece::Group(g))),
                index(Piece::Bone(parent(j))),
            ]
            .into_iter()
            .flatten()
            .chain(frame_pieces(&frames_read(j)))
            .chain(behind_peers[j].iter().flat_map(|&k| {
                let frames = front_hinge[k].map_or(&[][..], |h| h.frames.as_slice());
                index(Piece::Drawing(k))
                    .into_iter()
                    .chain(frame_pieces(frames))
            }))
            .collect(),
        })
        .collect();
    let drawings: Vec<OnceLock<Drawing>> = (0..nj).map(|_| OnceLock::new()).collect();
    let hints: Vec<OnceLock<GroupHints>> = groups.iter().map(|_| OnceLock::new()).collect();
    let outs: Vec<OnceLock<BoneOut>> = (0..nj).map(|_| OnceLock::new()).collect();
    let root = OnceLock::new();
    let beside = Beside::new(other);
    let zeros = vec![0.0; nf];
    let no_hint = vec![None; nf];
    // Two threads when the shot is long enough to pay.
    run_graph(&deps, nf * nj >= 4000, |t| match pieces[t] {
        Piece::Drawing(j) => {
            let _ = drawings[j].set(bone_drawings(input, tracks, j, parent(j)));
        }
        Piece::Group(g) => {
            let all: Vec<&[Option<(DVec2, DVec2)>]> = drawings
                .iter()
                .map(|d| d.get().map_or(&[][..], Vec::as_slice))
                .collect();
            let turns = body.first_of(&group_frames[g]);
            let _ = hints[g].set(sibling_hints(
                input,
                &all,
                [groups[g]],
                turns,
                trunk.as_ref(),
                gain,
                params.margins,
                noise,
                &feet,
            ));
        }
        Piece::Frame(k) => {
            let group_hints = &finished(&hints[body.groups[k]]).bits;
            let drawn = |c: usize| finished(&drawings[c]).as_slice();
            body.work_out(k, input, tracks, group_hints, drawn, noise);
        }
        Piece::Bone(j) => {
            let p = parent(j);
            let hint = group_of[j].map_or(&no_hint, |g| &finished(&hints[g]).bits[j]);
            let parent_z = if p == 0 {
                &zeros
            } else {
                &finished(&outs[p]).zrel
            };
            let drawing = finished(&drawings[j]);
            let solved = |k: usize| finished(&outs[k]).bone.as_slice();
            let upper = upper_of[j];
            let lower_of = lower_of[j];
            let front_of = |k: usize| {
                let h = front_hinge[k]?;
                Some((h.front?, body.first_of(&h.frames)?))
            };
            let priors = BonePriors {
                // A hinge on this bone, with the upper bone as solved and the body's turn.
                hinge: lower_of.and_then(|h| {
                    Some(HingeInput {
                        hinge: h,
                        upper: solved(h.joint),
                        rot: body.first_of(&h.frames)?,
                    })
                }),
                front: front_of(j),
                behind: behind(j),
                // Where the user put one of the body's arms far behind it, its other arms swing
                // there too.
                peer_told: behind_peers[j].iter().any(|&k| {
                    front_of(k).is_some_and(|(fw, rots)| {
                        told_far_behind(input, k, finished(&drawings[k]).as_slice(), fw, rots)
                    })
                }),
                outward: upper.and_then(|h| h.outward),
                // Not a hinge's bone. A forearm or shin hangs from its elbow or knee, not from
                // the body's turn (a figure bowing with its arms hanging). A thigh or upper arm
                // turns on a ball joint through a wide range: a run whose one reading keeps
                // near the rest direction is no sign that it is the bone's (a leg raised
                // forward seen from the front and a little above: its mirror image, swung
                // back, stays nearer the leg's rest direction).
                rest: if lower_of.is_some() || upper.is_some() {
                    None
                } else {
                    body.first_of(&rest_cands[j])
                },
                trunk: trunk.as_ref().and_then(|t| Some((t.front, t.lean[j]?))),
                child: upper.and_then(|h| {
                    Some(ChildInput {
                        hinge: h,
                        lower: finished(&drawings[h.lower]).as_slice(),
                        rot: body.first_of(&h.frames)?,
                    })
                }),
                gain,
            };
            let o = solve_bone(input, params, j, parent_z, hint, drawing, &priors);
            let _ = outs[j].set(o);
        }
        Piece::Root => {
            let _ = root.set(root_positions(input, params, noise));
        }
        Piece::Beside => beside.run(),
    });
    let beside = beside.into_inner();
    let mut outs: Vec<Option<BoneOut>> = outs.into_iter().map(OnceLock::into_inner).collect();
    if noise > 0.0 {
        for &p in &groups {
            refine_rigid_group(input, &members[p], p, &mut outs, noise);
        }
    }
    let root = root.into_inner().unwrap_or_default();
    let user = |f: usize, j: usize| frames[f].depth.get(j).copied().flatten();
    let rests: Vec<Depth> = (0..nj).map(|j| rest_bit(skel, j)).collect();
    // A frame's bit of bone j: the solve's, else the user's, else the rest pose's side.
    let bit = |solved: Option<Depth>, given: Option<Depth>, j: usize| {
        solved.or(given).unwrap_or(rests[j])
    };
    // The frames `fs` (in order): the bits, which of them the program chose, and the pose. Joint
    // by joint over the frames, so that each bone's solution is read in order.
    let assemble = |outs: &[Option<BoneOut>], fs: &[usize]| -> Vec<Assembled> {
        let mut out: Vec<Assembled> = fs
            .iter()
            .map(|&f| {
                let mut pose = FramePose::absent(nj);
                pose.joints[0] = root.get(f).copied().flatten();
                (pose, Vec::with_capacity(nj), Vec::with_capacity(nj))
            })
            .collect();
        for (j, o) in outs.iter().enumerate().take(nj) {
            let o = o.as_ref();
            let parent = skel.joints[j].parent;
            // Each bone's clamps are in frame order, at most one a frame.
            let clamps = o.map_or(&[][..], |o| o.clamps.as_slice());
            let mut k = clamps.partition_point(|c| c.0 < fs.first().copied().unwrap_or(0));
            for (&f, (pose, bits, proposed)) in fs.iter().zip(out.iter_mut()) {
                let given = user(f, j);
                bits.push(bit(o.and_then(|o| o.bits[f]), given, j));
                proposed.push(parent.is_some() && given.is_none());
                if noise <= 0.0 || j == 0 {
                    continue;
                }
                let bone = o.and_then(|o| o.bone[f]);
                if let (Some(pp), Some(b)) = (pose.joints[parent.unwrap_or(0)], bone) {
                    pose.joints[j] = Some(pp + b);
                }
                while k < clamps.len() && clamps[k].0 < f {
                    k += 1;
                }
                if let Some((_, c)) = clamps.get(k).filter(|c| c.0 == f) {
                    pose.clamped.push(*c);
                }
            }
        }
        if noise <= 0.0 {
            for (&f, (pose, bits, _)) in fs.iter().zip(out.iter_mut()) {
                *pose = solve_frame(skel, &frames[f], bits, input.scales_at(f), 0.0);
            }
        }
        out
    };
    // The held contacts' flips are looked for while the frames are put together from the bones
    // as solved; the frames a flip turns are put together again after it.
    let (assembled, flips) = map_chunks_beside(
        nf,
        nf * nj >= 4000,
        |fs| assemble(&outs, &fs.collect::<Vec<usize>>()),
        || {
            held_contact_flips(
                input,
                tracks,
                &outs,
                &group_of,
                (&hinges, &body, gain),
                noise,
                span_px,
            )
        },
    );
    let mut poses = Vec::with_capacity(nf);
    let mut bits = Vec::with_capacity(nf);
    let mut proposed = Vec::with_capacity(nf);
    for (pose, b, p) in assembled {
        poses.push(pose);
        bits.push(b);
        proposed.push(p);
    }
    for fl in &flips {
        let Some(o) = outs[fl.joint].as_mut() else {
            continue;
        };
        // (`zrel` is left as it was: only the bones' solves read it, and they are done.)
        for f in fl.start..fl.end {
            if let Some(b) = o.bone[f].as_mut() {
                b.z = -b.z;
            }
            o.bits[f] = o.bits[f].map(Depth::flipped);
            // The inference chose the other side here: as unsure as it gets.
            if let Some(m) = o.margin.get_mut(f) {
                *m = 0.0;
            }
        }
    }
    // A flipped bone's bit and the joints it carries, put together again as `assemble` does
    // (flips come only with noise, where a pose is its bones added up).
    for fl in &flips {
        let j = fl.joint;
        let Some(o) = outs[j].as_ref() else {
            continue;
        };
        // Parents come before their children.
        let carried: Vec<usize> = (j..nj).filter(|&k| skel.is_descendant(k, j)).collect();
        for f in fl.start..fl.end {
            bits[f][j] = bit(o.bits[f], user(f, j), j);
            let pose = &mut poses[f];
            for &k in &carried {
                let parent = skel.joints[k].parent.unwrap_or(0);
                let bone = outs[k].as_ref().and_then(|o| o.bone[f]);
                pose.joints[k] = match (pose.joints[parent], bone) {
                    (Some(pp), Some(b)) => Some(pp + b),
                    _ => None,
                };
            }
        }
    }
    let doubt = if params.margins {
        let hints: Vec<GroupHints> = hints.into_iter().flat_map(OnceLock::into_inner).collect();
        doubts(&outs, &hints, &group_of, &proposed)
    } else {
        Vec::new()
    };
    let mut sol = finish(input, poses, bits, proposed);
    sol.doubt = doubt;
    (sol, beside)
}

/// The depths of the members of the sibling group at joint `p`, refined together frame by frame
/// ([`super::rigid`]: the products of their depths the group's rigidity fixes), where every member
/// is solved. Only a group of `p`'s own children: one reached through a point joint (CMU's
/// hips, its collar joints) may turn at that joint. A user's bit keeps its side; a bone turned to
/// the other side by the refinement is proposed on it.
fn refine_rigid_group(
    input: &ShotInput,
    members: &[usize],
    p: usize,
    outs: &mut [Option<BoneOut>],
    noise: f64,
) {
    let skel = input.skeleton;
    if !own_group(skel, members, p) {
        return;
    }
    let nf = input.frames.len();
    let mut group: Vec<rigid::Member> = Vec::with_capacity(members.len());
    let mut z = [0.0; rigid::MAX_MEMBERS];
    for f in 0..nf {
        group.clear();
        for &c in members {
            let Some(b) = outs[c].as_ref().and_then(|o| o.bone[f]) else {
                break;
            };
            group.push(rigid::Member {
                offset: skel.joints[c].offset,
                drawn: b.truncate(),
                z: b.z,
                var: drawn_var(input, c, f, noise),
            });
        }
        if group.len() < members.len() || !rigid::refine(&group, &mut z) {
            continue;
        }
        for ((&c, m), &zc) in members.iter().zip(&group).zip(&z) {
            let Some(o) = outs[c].as_mut() else { continue };
            let mut zc = zc;
            let user = input.frames[f].depth.get(c).copied().flatten();
            if let Some(u) = user {
                if u.sign() * zc < 0.0 {
                    zc = 0.0;
                }
            } else if zc * m.z < 0.0 {
                o.bits[f] = Some(Depth::from_dz(zc));
            }
            let r = skel.bone_length(c);
            let v = m.drawn.extend(zc);
            let l = v.length();
            o.bone[f] = Some(if l > 1e-12 * r { v * (r / l) } else { v });
        }
    }
}

/// Whether `members` (at least two) are bones of `p`'s own children, rigid with each other
/// whatever the pose: not reached through a point joint ([`Skeleton::is_point`]: CMU's hip and
/// collar joints), which may turn.
fn own_group(skel: &Skeleton, members: &[usize], p: usize) -> bool {
    members.len() >= 2 && members.iter().all(|&c| skel.joints[c].parent == Some(p))
}

/// The noise variance per coordinate of bone `j`'s drawn vector at frame f, in skeleton units
/// (two clicks of `noise` pixels).
fn drawn_var(input: &ShotInput, j: usize, f: usize, noise: f64) -> f64 {
    let bppu = input.scales_at(f).bone_ppu(input.skeleton, j);
    2.0 * noise * noise / (bppu * bppu)
}

/// The stretches of bones on the chains between contacts to read the other way
/// ([`super::contact`]); none without two contacts, click noise or a known figure size.
fn held_contact_flips(
    input: &ShotInput,
    tracks: &Tracks,
    outs: &[Option<BoneOut>],
    group_of: &[Option<usize>],
    (hinges, body, gain): (&[Hinge], &BodyFrames, f64),
    noise: f64,
    span_px: f64,
) -> Vec<super::contact::Flip> {
    let skel = input.skeleton;
    let nf = input.frames.len();
    if skel.contacts.len() < 2
        || noise.is_nan()
        || noise <= 0.0
        || !span_px.is_finite()
        || span_px <= 0.0
    {
        return Vec::new();
    }
    let z: Vec<Vec<Option<f64>>> = outs
        .iter()
        .map(|o| match o {
            Some(o) => o.bone.iter().map(|b| b.map(|v| v.z)).collect(),
            None => vec![None; nf],
        })
        .collect();
    // A bone a rigid group turns with its siblings is not turned alone, nor a bit the user set.
    let free: Vec<Vec<bool>> = (0..skel.len())
        .map(|j| {
            (0..nf)
                .map(|f| {
                    group_of[j].is_none()
                        && input.frames[f].depth.get(j).copied().flatten().is_none()
                })
                .collect()
        })
        .collect();
    // The depth between the contacts is a sum of bones' depths, each some HELD_NOISE of the
    // figure's span per pixel of click noise off.
    let sd = HELD_NOISE * skel.rest_span() * noise * 500.0 / span_px;
    // What turning bone j over s..e does to the hinge priors it takes part in, weighed as in the
    // inference: a thigh turned alone may leave its knee bent sideways or forward.
    let prior = |j: usize, s: usize, e: usize, z: &[Vec<Option<f64>>]| -> f64 {
        let mut d = 0.0;
        for h in hinges.iter().filter(|h| h.lower == j || h.joint == j) {
            let Some(rots) = body.first_of(&h.frames) else {
                continue;
            };
            let rl = skel.bone_length(h.lower);
            for f in s..e {
                let vu = outs[h.joint].as_ref().and_then(|o| o.bone[f]);
                let vl = outs[h.lower].as_ref().and_then(|o| o.bone[f]);
                let (Some(vu), Some(vl), Some(zu), Some(zl), Some(rot)) =
                    (vu, vl, z[h.joint][f], z[h.lower][f], rots[f])
                else {
                    continue;
                };
                let turn = HingeTurn::new(skel, h, rot);
                let cost = |zu: f64, zl: f64| {
                    let up = DVec3::new(vu.x, vu.y, zu);
                    let c = turn.fold_costs(h, vl.truncate(), zl.abs(), up, gain);
                    if zl >= 0.0 {
                        c[0]
                    } else {
                        c[1]
                    }
                };
                let (zu2, zl2) = if h.joint == j { (-zu, zl) } else { (zu, -zl) };
                d += rl * rl * (cost(zu2, zl2) - cost(zu, zl));
            }
        }
        d
    };
    super::contact::held_flips(
        skel,
        &super::contact::HeldInput {
            rel: &tracks.rel,
            z: &z,
            free: &free,
            still_px: HELD_STILL * span_px,
            min_frames: HELD_MIN_FRAMES,
            need_per_frame: HELD_GAIN * sd * sd,
            prior: &prior,
        },
    )
}

/// How far the drawn vector between two contacts may be from its mean over a stretch, as a share
/// of the figure's rest span on screen, for them to count as held ([`super::contact`]): 5 px on
/// a 500 px figure (a foot at rest in the motion capture moves under 0.003 of the span a frame;
/// the click noise left in the smoothed tracks adds the rest). Accuracy benchmark, 1 px,
/// first-frame bits (ten seeds / the held-out motion of `docs/accuracy.md`, sixteen seeds), with
/// the hinge priors in the decision: 0.008 37.09 / 27.1 mm, 0.01 37.06 / 26.1 (without the cue
/// 37.45 / 32.65). A bound on each step instead of on the distance to the mean let a straight
/// leg swung out sideways, seen from the side, count as held (its foot's drawing hardly moves
/// while its depth does).
pub const HELD_STILL: f64 = 0.01;

/// Fewest frames a held stretch of two contacts lasts (4, 6 or 10 alike: 37.3 mm, 26.2 on the
/// held-out motion, before the hinge priors were weighed).
pub const HELD_MIN_FRAMES: usize = 6;

/// The noise of the depth between two contacts, as a share of the figure's span per pixel of
/// click noise on a 500 px figure (some 17 mm at 1 px: several bones' depths, each off by some
/// 5-10 mm).
pub const HELD_NOISE: f64 = 0.01;

/// How much a flip must steady the held depth, per frame it turns, in squared [`HELD_NOISE`]
/// (before the hinge priors were weighed: 1 37.3 / 26.6 mm, 2 37.33 / 26.2, 4 37.3 / 26.35).
/// Weighing each stretch's flip against the log-odds of the inference's reading there (its
/// margin's [`super::ask::wrong_chance`]) in place of this and the priors did worse (37.3-39.0
/// mm, 30 fps 38.8-42.6).
pub const HELD_GAIN: f64 = 2.0;

/// Per frame and joint, how sure the inference is of a proposed bit ([`ShotSolution::doubt`]):
/// the bone's own margin, or where its sibling group told its side, the group's.
fn doubts(
    outs: &[Option<BoneOut>],
    hints: &[GroupHints],
    group_of: &[Option<usize>],
    proposed: &[Vec<bool>],
) -> Vec<Vec<f64>> {
    let at = |j: usize, f: usize| -> f64 {
        let own = outs[j]
            .as_ref()
            .and_then(|o| o.margin.get(f).copied())
            .unwrap_or(f64::INFINITY);
        let group = group_of[j]
            .and_then(|g| hints.get(g))
            .filter(|h| h.bits[j][f].is_some())
            .and_then(|h| h.margin.get(f).copied());
        group.map_or(own, |m| m.min(own))
    };
    proposed
        .iter()
        .enumerate()
        .map(|(f, row)| {
            row.iter()
                .enumerate()
                .map(|(j, &p)| if p { at(j, f) } else { f64::INFINITY })
                .collect()
        })
        .collect()
}

/// Below the cosine a stiff bone keeps in a run, how much more is free.
const STIFF_SLACK: f64 = 0.05;

/// Adds the cost of readings away from a stiff bone's rest direction (`cos[k]`: the cosine of
/// the near and far readings with it, per frame of the run), when the run shows the bone stiff:
/// one of its readings keeps at least [`REST_COS`] in [`REST_SHARE`] of the frames. Within the
/// slack, the reading nearer the rest direction is a little cheaper ([`REST_PULL`]).
fn stiff_prior(prior: &mut [[f64; 2]], cos: &[Option<[f64; 2]>], r: f64, gain: f64) {
    let mut best: Vec<f64> = cos.iter().flatten().map(|c| c[0].max(c[1])).collect();
    if best.is_empty() {
        return;
    }
    let k = ((1.0 - REST_SHARE) * (best.len() - 1) as f64) as usize;
    let (_, low, _) = best.select_nth_unstable_by(k, f64::total_cmp);
    let low = *low;
    if low < REST_COS {
        return;
    }
    // How stiff: the cosine the bone keeps in this run (a spine segment's is near 1, a hand's
    // lower); a reading is measured against what is left of it.
    let thr = REST_COS.max(low - STIFF_SLACK);
    let scale = 1.0 / (1.0 - thr).max(1e-3);
    for (pr, c) in prior.iter_mut().zip(cos) {
        if let Some(c) = c {
            for side in 0..2 {
                let v = (thr - c[side]).max(0.0) * scale;
                pr[side] += gain * r * r * (REST_WEIGHT * v * v + REST_PULL * (1.0 - c[side]));
            }
        }
    }
}

/// A frame put together: its pose, bits and which of them the program chose.
type Assembled = (FramePose, Vec<Depth>, Vec<bool>);

/// What one bone's solve gives, per frame.
struct BoneOut {
    bone: Vec<Option<DVec3>>,
    bits: Vec<Option<Depth>>,
    zrel: Vec<f64>,
    clamps: Vec<(usize, Clamp)>,
    /// Per frame, the inference's margin over the squared bone length (infinite where a bit
    /// decided; empty unless asked for).
    margin: Vec<f64>,
}

/// A sibling group's near/far hints per member joint and frame, and (when asked for) the group
/// inference's margin over the members' summed squared lengths, per frame.
struct GroupHints {
    bits: Vec<Vec<Option<Depth>>>,
    margin: Vec<f64>,
}

/// A hinge prior on the bone being solved: the upper bone as solved and, per frame, the rotation
/// of the body part that carries the hinge's side.
struct HingeInput<'a> {
    hinge: &'a Hinge,
    upper: &'a [Option<DVec3>],
    rot: Turns<'a>,
}

/// A hinge on the bone's child ([`BonePriors::child`]): the lower bone's drawing and, per frame,
/// the rotation of the body part that carries the hinge's side.
struct ChildInput<'a> {
    hinge: &'a Hinge,
    lower: &'a [Option<(DVec2, DVec2)>],
    rot: Turns<'a>,
}

/// Per frame, the rotation from the rest pose of a body part ([`BodyFrames`]).
type Turns<'a> = &'a [Option<DMat3>];

/// The pose priors on the bone being solved, each with what it needs per frame.
struct BonePriors<'a> {
    /// The bone is a hinge's lower bone.
    hinge: Option<HingeInput<'a>>,
    /// The bone is a hinge's upper bone or an elbow's forearm: the body's forward direction
    /// (rest pose) and its turns.
    front: Option<(DVec3, Turns<'a>)>,
    /// The bone pays for pointing behind the body ([`FRONT_WEIGHT`]): an upper arm or a
    /// forearm (for a thigh the forward direction serves [`BonePriors::outward`]).
    behind: bool,
    /// The user's bits put one of the bone's peers for [`BonePriors::behind`] (the body's other
    /// upper arms, or forearms) far behind the body ([`told_far_behind`]): the prior is off.
    peer_told: bool,
    /// The bone is a hinge's upper bone: the limb's outward direction (rest pose), carried by
    /// the turns of [`BonePriors::front`].
    outward: Option<Outward>,
    /// The turns of the body part that carries the bone's rest direction.
    rest: Option<Turns<'a>>,
    /// The bone is a hinge's upper bone: the lower bone's drawing, and the turns. Each reading of
    /// this bone pays what the better reading of the lower bone would pay its hinge prior then
    /// ([`CHILD_WEIGHT`]): a thigh read the wrong way often leaves no shin reading that folds
    /// backward within the knee's wedge.
    child: Option<ChildInput<'a>>,
    /// The bone is a trunk bone ([`trunk_bones`]): the body's forward direction (rest pose),
    /// carried by the turns of [`BonePriors::rest`], and the bone's rest lean.
    trunk: Option<(DVec3, f64)>,
    /// Multiplies every prior's weight ([`prior_gain`]).
    gain: f64,
}

/// How much the pose priors weigh, for click noise `noise_px` on a figure whose rest span is
/// `span_px` pixels: the less the clicks say, the more. With exact clicks the drawings decide
/// nearly everything and a prior is best a tie-breaker; at 1 px on a 500 px figure the priors
/// decide most passes near the picture plane. On the accuracy benchmark (first-frame bits, the
/// same gain for every prior): exact clicks 30.4 mm with none, 13.4 at 0.02, 14.5 at 0.05, 19.2
/// at 1; 0.25 px 42.3 mm at 0.3, 43.2 at 1; 0.5 px 50.8 at 1, 51.0 at 4, 55.6 at 0.1; 1 px (ten
/// seeds) 67.0 at 1, 65.9 at 4, 66.1 at 8; 2 px 84.9 at 1, 81.1 at 4, 80.7 at 8. The curve
/// `4 v^1.5` (v the noise relative to a 500 px figure) passed through these, between a floor
/// and a cap. With the limb priors of 16 December the priors pay at a higher gain (ten seeds,
/// 1 px: 2 47.6 mm, 4 46.3, 6 46.3, 10 45.3, 12 45.1, 16 44.9, 30 45.1; 2 px with `12 v^1.5`
/// capped at 16 or 40: 65.7-65.8 against 66.1; 0.25 px 27.6 against 27.4): `12 v^1.5`.
pub fn prior_gain(noise_px: f64, span_px: f64) -> f64 {
    let v = if span_px > 0.0 && span_px.is_finite() && noise_px.is_finite() {
        noise_px.max(0.0) * 500.0 / span_px
    } else {
        1.0
    };
    (PRIOR_GAIN_AT_1PX * v.powf(1.5)).clamp(PRIOR_GAIN_FLOOR, PRIOR_GAIN_CAP)
}

/// [`prior_gain`] at 1 px on a 500 px figure.
pub const PRIOR_GAIN_AT_1PX: f64 = 12.0;
/// [`prior_gain`] with exact clicks: a tie-breaker.
pub const PRIOR_GAIN_FLOOR: f64 = 0.03;
/// [`prior_gain`] at most.
pub const PRIOR_GAIN_CAP: f64 = 32.0;

/// Weight of the lower bone's hinge prior on its upper bone's readings (`BonePriors::child`),
/// against the hinge prior's own. On the accuracy benchmark (16 December, ten seeds,
/// first-frame bits, 1 px): none 48.9 mm, 1 46.9, 3 46.3, 10 47.0, 30 49.1; with 3, exact clicks
/// 10.1 to 8.8 mm, 2 px 67.0 to 66.1.
pub const CHILD_WEIGHT: f64 = 3.0;

/// Weight of the prior that an upper arm or a forearm does not point behind the body
/// ([`wrong_side_cost`] of its cosine with the forward direction), as the hinge prior's
/// ([`super::prior::HINGE_WEIGHT`]).
///
/// Measured 17 December (ten seeds, first-frame bits, 1 px): the forearms' prior, 40.2 to 39.7
/// mm (margin 0: 42.0, 0.15: 40.2, 0.5: 39.7; weight 3 with 0.15: 40.6), exact clicks 8.45 to
/// 8.13, 2 px 56.0 to 54.9, the scale estimated 42.9 to 42.4; on the held-out file of
/// `docs/accuracy.md` 45.7 to 45.5. The upper arms' margin at 0.2: 40.6 mm, 0.45: 43.8. Thighs
/// had the prior too until then; without it (their knee and outward priors decide) 39.7 mm
/// still, the held-out file 45.5 to 44.5 and exact clicks there 14.4 to 11.5 (a thigh's margin
/// of 0.2: 47.3; of 0.45 or more, as none).
pub const FRONT_WEIGHT: f64 = 1.0;
/// How far behind the body (cosine with the forward direction) an upper arm or a forearm may
/// point for free: an arm swings back some 30 degrees, and a forearm points back only with the
/// hands behind the back or the head.
pub const FRONT_MARGIN: f64 = 0.3;

/// How much more behind the body (in [`wrong_side_cost`]: the squared cosine past
/// [`FRONT_MARGIN`]) than the other reading a user's bit may put an upper arm or a forearm before
/// the bone's behind-the-body prior is left off for its run: some 0.2 of cosine past the margin.
/// Measured (first-frame bits, 1 px): the benchmark's motions unchanged (ten seeds; no first
/// frame has an arm so far back); a held-out run whose right arm swings 66 degrees back, given
/// so in the first frame and read in front from the second on: 60.2 to 47.9 mm (two seeds; exact
/// clicks 31.9 to 20.7). Thresholds of 0.01 to 0.17: the same.
pub const BEHIND_AS_TOLD: f64 = 0.04;

/// Whether a user's bit `b` puts a bone well behind the body: the behind-the-body costs
/// ([`wrong_side_cost`] past [`FRONT_MARGIN`]) of its two readings, whose cosines with the
/// forward direction are `cos` (near, far), differ by more than [`BEHIND_AS_TOLD`] against the
/// other reading.
fn told_behind(b: Depth, cos: [f64; 2]) -> bool {
    let cost = cos.map(|c| wrong_side_cost(c, FRONT_MARGIN));
    cost[b as usize] - cost[1 - b as usize] > BEHIND_AS_TOLD
}

/// Whether the user's bits put bone `j`, drawn `drawing` ([`bone_drawings`]), far behind the
/// body in some frame: well behind ([`told_behind`]), its reading's cosine with the body's
/// forward `fw` (rest pose, turned by `rots`) below [`PEER_BEHIND_COS`]. A runner's arms swing
/// back in turn: the first frame's bits put one far back and the other near hanging.
fn told_far_behind(
    input: &ShotInput,
    j: usize,
    drawing: &[Option<(DVec2, DVec2)>],
    fw: DVec3,
    rots: Turns,
) -> bool {
    let r = input.skeleton.bone_length(j);
    input.frames.iter().enumerate().any(|(f, frame)| {
        let (Some(b), Some((_, q)), Some(rot)) =
            (frame.depth.get(j).copied().flatten(), drawing[f], rots[f])
        else {
            return false;
        };
        let cos = reading_cos(q, bone_depth(r, q.length()).0, rot * fw);
        told_behind(b, cos) && cos[b as usize] < PEER_BEHIND_COS
    })
}

/// How far behind the body (cosine with the forward direction) the user's bit must put an arm
/// for the body's other arms to lose their behind-the-body prior ([`told_far_behind`]): an arm
/// swung some 50 degrees back from the body's side. One arm alone goes back 40 degrees in a dab
/// or a wave while the other stays in front; farther, the shoulders are in a runner's swing.
/// Measured (first-frame bits, 1 px, two seeds): a held-out run whose left upper arm swings back
/// as far as the right one was given, 45.2 to 33.3 mm (the default views; 55.5 to 32.9 from four
/// others), the other thirteen held-out captures within 0.3 mm, the benchmark's motions the same
/// bit for bit (no first frame puts an arm so far back). Without the threshold (any arm told
/// behind), 40 asked bits (`--ask 40`) put the dab's right upper arm back to a cosine of -0.66
/// and its left one was read behind the face: the dab from the front 23.2 to 29.8 mm. The
/// other arms' margin taken down to the told arm's cosine instead of their prior off: the run
/// 36.0 mm.
pub const PEER_BEHIND_COS: f64 = -0.75;

/// Weight of the prior that a stiff bone stays near its rest direction in the body's frame
/// (the squared shortfall of the cosine below [`REST_COS`]), as [`super::prior::HINGE_WEIGHT`].
/// With the limb and trunk priors (16 December, ten seeds, first-frame bits): 1 px 0.1 43.2 mm,
/// 0.3 42.9, 0.5 43.1, 1 43.3, 3 44.1; with 0.3 exact clicks 8.8 to 8.5, 2 px 64.3 to 64.0 (the
/// hinge and front weights at 0.3 or 3: 43.7-44.7, no better than 1). Thighs and upper arms
/// had it too until 17 December; without it (ten seeds, 1 px, first-frame bits) 39.7 to 39.8
/// mm, the scale estimated 42.4 both, 2 px 54.9 to 55.2, at 30 fps 41.1 to 41.4; the held-out
/// file of `docs/accuracy.md` 44.5 to 33.4 mm, exact clicks there 11.5 to 0.00, 2 px 53.9 to
/// 43.9 (a thigh touching the picture plane in a crouch and coming back was read crossing it
/// for 190 frames: the mirror image stayed nearer the rest direction).
pub const REST_WEIGHT: f64 = 0.3;
/// Weight of a stiff bone's pull toward its rest direction, `1 - cos` of a reading with it, as
/// [`REST_WEIGHT`]: a tie-breaker where both readings are within the slack (a spine segment of
/// a figure seen a little from above, both readings some 10 degrees off the picture plane, whose
/// sign the clicks' noise flips at no cost to the dynamic programming). On the accuracy benchmark
/// (ten seeds, first-frame bits; the table's motions / the held-out file of `docs/accuracy.md`):
/// none 39.8 / 33.4 mm, 0.005 39.1 / 33.3, 0.01 39.1 / 33.3, 0.02 39.0 / 34.1; with 0.005 the
/// scale estimated 42.4 / 36.6 to 41.8 / 36.9, 2 px 55.2 / 43.9 to 54.5 / 44.4, exact clicks 8.13
/// / 0.00 both (0.01: the held-out file's scale estimated 37.2, 2 px 45.2, exact clicks 0.48).
/// The gain is spread over the stiff bones (at 0.01, six seeds: only the trunk's 39.5 mm, only
/// the other bones alone 39.45, against 39.8 without and 39.0 everywhere). Through the command line at the files' own 30 fps the held-out file read
/// 33.6 to 35.2 mm (24 runs): on a motion the priors were not tuned on it is no clear gain.
pub const REST_PULL: f64 = 0.005;
/// The cosine with its rest direction a stiff bone keeps (60 degrees).
pub const REST_COS: f64 = 0.5;
/// A bone is stiff in a run of frames when one of its readings keeps [`REST_COS`] in this share
/// of them.
pub const REST_SHARE: f64 = 0.98;

/// A piece of [`solve_shot_with_tracks`]: a bone's drawing (by its end joint), a sibling group's
/// hints (by its index), a body frame's turns (by its index), a bone's solve, the root's track,
/// the work run beside.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Drawing(usize),
    Group(usize),
    Frame(usize),
    Bone(usize),
    Root,
    /// The work run beside ([`solve_shot_beside`]).
    Beside,
}

/// The root's track, smoothed like the bones (its own noise only), in the picture plane.
fn root_positions(input: &ShotInput, params: &TemporalParams, noise: f64) -> Vec<Option<DVec3>> {
    let frames = input.frames;
    let nf = frames.len();
    let mut root: Vec<Option<DVec3>> = vec![None; nf];
    for (s, e) in runs(nf, |f| click(&frames[f], 0).is_some()) {
        let mut xs: Vec<f64> = (s..e).map(|f| click(&frames[f], 0).unwrap().x).collect();
        let mut ys: Vec<f64> = (s..e).map(|f| click(&frames[f], 0).unwrap().y).collect();
        let lam = strength(&xs, &ys, noise * noise, params.xy_gain, Motion::Pose);
        if lam > 0.0 {
            smooth_pair(&mut xs, &mut ys, lam);
        }
        for f in s..e {
            let ppu = input.scales_at(f).pixels_per_unit;
            if ppu.is_finite() && ppu > 0.0 {
                let q = pixel_delta_to_plane(DVec2::new(xs[f - s], ys[f - s]), ppu);
                root[f] = Some(DVec3::new(q.x, q.y, 0.0));
            }
        }
    }
    root
}

/// The result of a piece another one waits for.
fn finished<T>(cell: &OnceLock<T>) -> &T {
    cell.get()
        .expect("a piece is finished before the pieces waiting for it start")
}

/// A bone's [`bone_drawing`] at every frame.
type Drawing = Vec<Option<(DVec2, DVec2)>>;

/// The bone from `p` to `j` at every frame of the shot (each frame's drawing worked out once, for
/// the bone's own solve and its sibling group).
fn bone_drawings(input: &ShotInput, tracks: &Tracks, j: usize, p: usize) -> Drawing {
    let skel = input.skeleton;
    let fixed_bppu = (input.scales.len() == 1).then(|| input.scales[0].bone_ppu(skel, j));
    let bppu = |f: usize| fixed_bppu.unwrap_or_else(|| input.scales_at(f).bone_ppu(skel, j));
    (0..input.frames.len())
        .map(|f| bone_drawing(input, tracks, j, p, f, bppu(f)))
        .collect()
}

/// Solves one bone over the shot: `parent_z` is its parent's depth relative to the root,
/// `drawing` its [`bone_drawings`], `priors` the pose priors on it.
#[allow(clippy::too_many_arguments)]
fn solve_bone(
    input: &ShotInput,
    params: &TemporalParams,
    j: usize,
    parent_z: &[f64],
    hint: &[Option<Depth>],
    drawing: &[Option<(DVec2, DVec2)>],
    priors: &BonePriors,
) -> BoneOut {
    let skel = input.skeleton;
    let frames = input.frames;
    let nf = frames.len();
    let noise = if params.noise_px.is_finite() {
        params.noise_px.max(0.0)
    } else {
        0.0
    };
    let noise_var = 2.0 * noise * noise;
    let mut out = BoneOut {
        bone: vec![None; nf],
        bits: vec![None; nf],
        zrel: vec![0.0; nf],
        clamps: Vec::new(),
        margin: if params.margins {
            vec![f64::INFINITY; nf]
        } else {
            Vec::new()
        },
    };
    let r = skel.bone_length(j);
    let fixed_bppu = (input.scales.len() == 1).then(|| input.scales[0].bone_ppu(skel, j));
    let bppu = |f: usize| fixed_bppu.unwrap_or_else(|| input.scales_at(f).bone_ppu(skel, j));
    let drawn = |f: usize| drawing[f];
    let mut last_sign: Option<Depth> = None;
    for (s, e) in runs(nf, |f| drawn(f).is_some()) {
        let len = e - s;
        let (raw, plane): (Vec<DVec2>, Vec<DVec2>) = (s..e).map(|f| drawn(f).unwrap()).unzip();
        // Clamps as the user drew them.
        for (k, d) in raw.iter().enumerate() {
            let f = s + k;
            let bp = bppu(f);
            let dl = d.length() / bp;
            if let Some(c) = clamp_report(j, r, dl, bp) {
                out.clamps.push((f, c));
            }
        }
        let xs: Vec<f64> = raw.iter().map(|d| d.x).collect();
        let ys: Vec<f64> = raw.iter().map(|d| d.y).collect();
        // The drawing's own motion, once: it sets the 2D smoothing and the depth fit's.
        let motion_px = motion_power(&xs, &ys, noise_var);
        let lam = strength_of(motion_px, len, noise_var, params.xy_gain);
        let depth_abs: Vec<f64> = plane.iter().map(|q| bone_depth(r, q.length()).0).collect();
        let fixed: Vec<Option<Depth>> = (s..e)
            .map(|f| frames[f].depth.get(j).copied().flatten())
            .collect();
        let mut prior = vec![[0.0; 2]; len];
        if fixed.iter().all(|b| b.is_none()) {
            // Nothing anchors this run: the side it had before, else the rest pose's.
            let want = last_sign.unwrap_or_else(|| rest_bit(skel, j));
            let tiny = 1e-9 * r * r;
            prior[0] = match want {
                Depth::Near => [0.0, tiny],
                Depth::Far => [tiny, 0.0],
            };
        }
        if let Some(h) = &priors.hinge {
            for (k, pr) in prior.iter_mut().enumerate() {
                let f = s + k;
                let (Some(up), Some(rot)) = (h.upper[f], h.rot[f]) else {
                    continue;
                };
                let turn = HingeTurn::new(skel, h.hinge, rot);
                let costs = turn.fold_costs(h.hinge, plane[k], depth_abs[k], up, priors.gain);
                for (p, c) in pr.iter_mut().zip(costs) {
                    *p += r * r * c;
                }
            }
        }
        if let Some((fw, rots)) = priors.front {
            // The readings' cosines with the forward direction, kept apart until the user's bits
            // are read.
            let mut forward_cos = vec![[0.0; 2]; if priors.behind { len } else { 0 }];
            for (k, pr) in prior.iter_mut().enumerate() {
                let Some(rot) = rots[s + k] else { continue };
                let cf = reading_cos(plane[k], depth_abs[k], rot * fw);
                if let Some(b) = forward_cos.get_mut(k) {
                    *b = cf;
                }
                // Across the body, on the same turn and forward cosine.
                if let Some(ow) = &priors.outward {
                    let c = reading_cos(plane[k], depth_abs[k], rot * ow.dir);
                    for side in 0..2 {
                        pr[side] += priors.gain * r * r * crossing_cost(ow, c[side], cf[side]);
                    }
                }
            }
            // Where the user put the bone well behind the body, this body's arm goes there: the
            // prior is off for the run.
            let told = fixed
                .iter()
                .zip(&forward_cos)
                .any(|(b, c)| b.is_some_and(|b| told_behind(b, *c)));
            if !told && !priors.peer_told {
                let w = priors.gain * FRONT_WEIGHT * r * r;
                for (p, c) in prior.iter_mut().zip(&forward_cos) {
                    p[0] += w * wrong_side_cost(c[0], FRONT_MARGIN);
                    p[1] += w * wrong_side_cost(c[1], FRONT_MARGIN);
                }
            }
        }
        if let Some(ChildInput {
            hinge: h,
            lower,
            rot: rots,
        }) = priors.child
        {
            let rl = skel.bone_length(h.lower);
            for (k, pr) in prior.iter_mut().enumerate() {
                let f = s + k;
                let (Some(rot), Some((_, pl))) = (rots[f], lower[f]) else {
                    continue;
                };
                let al = bone_depth(rl, pl.length()).0;
                let user = frames[f].depth.get(h.lower).copied().flatten();
                let turn = HingeTurn::new(skel, h, rot);
                // The two readings of this bone, unit.
                let n = (plane[k].length_squared() + depth_abs[k] * depth_abs[k]).sqrt();
                let inv = if n > 0.0 && n.is_finite() {
                    1.0 / n
                } else {
                    0.0
                };
                for (p, sign) in pr.iter_mut().zip([1.0, -1.0]) {
                    let up = DVec3::new(plane[k].x, plane[k].y, sign * depth_abs[k]) * inv;
                    let costs = turn.fold_costs(h, pl, al, up, priors.gain);
                    // The better of the lower bone's readings (the user's, when set).
                    let best = match user {
                        Some(Depth::Near) => costs[0],
                        Some(Depth::Far) => costs[1],
                        None => costs[0].min(costs[1]),
                    };
                    *p += CHILD_WEIGHT * rl * rl * best;
                }
            }
        }
        if let (Some((fw, c_rest)), Some(rots)) = (priors.trunk, priors.rest) {
            for (k, pr) in prior.iter_mut().enumerate() {
                let Some(rot) = rots[s + k] else { continue };
                let c = reading_cos(plane[k], depth_abs[k], rot * fw);
                for (p, c) in pr.iter_mut().zip(c) {
                    *p += priors.gain * r * r * trunk_cost(c, c_rest);
                }
            }
        }
        // A stiff bone (a collar bone, a spine segment, a neck): one of its two
        // readings stays near its rest direction carried by the body's turn, all through the run.
        if let Some(rots) = priors.rest {
            let cos: Vec<Option<[f64; 2]>> = (0..len)
                .map(|k| {
                    Some(reading_cos(
                        plane[k],
                        depth_abs[k],
                        rest_dir(skel, j, rots[s + k]?),
                    ))
                })
                .collect();
            stiff_prior(&mut prior, &cos, r, priors.gain);
        }
        let base: Vec<f64> = (s..e).map(|f| parent_z[f]).collect();
        // The user's bits, else what the bone's sibling group says.
        let constraints: Vec<Option<Depth>> = (s..e).map(|f| fixed[f - s].or(hint[f])).collect();
        let (signs, margins) = infer(
            &depth_abs,
            1,
            Some(&base),
            params.own_weight,
            OrderWeights::JERK,
            &constraints,
            &prior,
            params.margins,
        );
        for (k, m) in margins.iter().flatten().enumerate() {
            out.margin[s + k] = m / (r * r).max(1e-300);
        }
        last_sign = signs.last().copied();
        let mut z: Vec<f64> = depth_abs
            .iter()
            .zip(&signs)
            .map(|(a, s)| s.sign() * a)
            .collect();
        if lam > 0.0 {
            // The depth fitted to the squared depths as clicked ([`fit_depths`]), from the
            // chosen sides, under a smoothness as strong as the click noise against the bone's
            // own motion.
            let (m, sigma, motion) = depth_data(&raw, r, noise_var, &bppu, s, motion_px);
            fit_depths(
                &mut z,
                &m,
                &sigma,
                params.z_gain / motion,
                &fixed,
                DEPTH_FIT_STEPS,
            );
        }
        // Once per run: for a zero-length bone this is a subnormal number, and making one
        // costs the processor a hundred cycles or more.
        let tiny = 1e-12 * r.max(1e-300);
        for k in 0..len {
            let f = s + k;
            let mut zk = z[k];
            if let Some(b) = fixed[k] {
                if b.sign() * zk < 0.0 {
                    zk = 0.0;
                }
            }
            let mut v = DVec3::new(plane[k].x, plane[k].y, zk);
            if lam > 0.0 {
                let l = v.length();
                if l > tiny {
                    v *= r / l;
                }
            }
            out.bone[f] = Some(v);
            out.zrel[f] = parent_z[f] + v.z;
            out.bits[f] = Some(fixed[k].unwrap_or(if lam > 0.0 {
                Depth::from_dz(zk)
            } else {
                signs[k]
            }));
        }
    }
    out
}

/// A run's squared depths as clicked (`r^2 - d^2`, the noise's bias `E|n|^2` added back; two
/// clicks per bone), their noise (about `2 r s`), and the bone's own motion (its drawing's
/// [`motion_power`], `motion_px`, in skeleton units squared).
fn depth_data(
    raw: &[DVec2],
    r: f64,
    nv: f64,
    bppu: &impl Fn(usize) -> f64,
    s: usize,
    motion_px: f64,
) -> (Vec<f64>, Vec<f64>, f64) {
    let m: Vec<f64> = raw
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let bp2 = bppu(s + k).powi(2);
            r * r - d.length_squared() / bp2 + 2.0 * nv / bp2
        })
        .collect();
    let noise = 2.0 * r * nv.sqrt();
    let sigma: Vec<f64> = (0..raw.len()).map(|k| noise / bppu(s + k)).collect();
    let bp = bppu(s + raw.len() / 2);
    (m, sigma, motion_px / (bp * bp))
}

/// The bone from `p` to `j` at frame f, where it can be solved: as clicked (pixels) and in the
/// picture plane from the smoothed tracks (skeleton units, at `bone_ppu` pixels per unit).
/// `None` without both clicks, a usable scale, or a drawing f64 can hold at that scale (such a
/// frame leaves the bone unsolved).
fn bone_drawing(
    input: &ShotInput,
    tracks: &Tracks,
    j: usize,
    p: usize,
    f: usize,
    bone_ppu: f64,
) -> Option<(DVec2, DVec2)> {
    if !(bone_ppu.is_finite() && bone_ppu > 0.0) {
        return None;
    }
    let smooth = tracks.rel[j][f]? - tracks.rel[p][f]?;
    let d = click(&input.frames[f], j)? - click(&input.frames[f], p)?;
    ((d.length() / bone_ppu).is_finite() && (smooth.length() / bone_ppu).is_finite())
        .then(|| (d, pixel_delta_to_plane(smooth, bone_ppu)))
}

/// In a sibling pattern `m` (bit i - 1 set: member i on the other side of member 0), member i's
/// side relative to member 0's.
fn pattern_sign(m: usize, i: usize) -> f64 {
    if i > 0 && (m >> (i - 1)) & 1 == 1 {
        -1.0
    } else {
        1.0
    }
}

/// Near/far of sibling bones chosen together: the bones leaving one joint are rigid with each
/// other (their rest offsets live in the same frame), so the angle between two of them fixes the
/// product of their depths (`z_i z_j = o_i . o_j - d_i . d_j`), and only the whole group's
/// mirror image is left to the inference over time, on the stacked depths of all of them (a
/// group is rarely all in the picture plane at once, where a single bone often is).
/// The groups are those at the joints `at`; `drawings` holds every member's [`bone_drawings`]
/// and every foot's (by joint; `feet` the skeleton's [`feet`], for a group's [`FeetForward`]).
#[allow(clippy::too_many_arguments)]
fn sibling_hints(
    input: &ShotInput,
    drawings: &[&[Option<(DVec2, DVec2)>]],
    at: impl IntoIterator<Item = usize>,
    turns: Option<Turns>,
    trunk: Option<&Trunk>,
    gain: f64,
    margins: bool,
    noise: f64,
    feet: &[usize],
) -> GroupHints {
    let skel = input.skeleton;
    let frames = input.frames;
    let nf = frames.len();
    let nj = skel.len();
    let mut out = vec![vec![None; nf]; nj];
    let mut margin = if margins {
        vec![f64::INFINITY; nf]
    } else {
        Vec::new()
    };
    for p in at {
        let members = sibling_members(skel, p);
        if members.len() < 2 {
            continue;
        }
        let k = members.len();
        let offsets: Vec<DVec3> = members.iter().map(|&c| skel.joints[c].offset).collect();
        let rest: Vec<Vec<f64>> = offsets
            .iter()
            .map(|a| offsets.iter().map(|b| a.dot(*b)).collect())
            .collect();
        let handed = Handedness::new(&offsets);
        // The group's side from the feet below it: all a flat group has (and a group nearly
        // flat has little more in its handedness).
        let feet_forward = trunk.and_then(|t| FeetForward::new(skel, p, &members, feet, t.front));
        let own = own_group(skel, &members, p);
        let refine = noise > 0.0 && own;
        // A shoulder girdle through point joints (CMU's collar joints, which shrug) is only
        // nearly rigid; a pelvis is one bone.
        let loose = !own && p != 0;
        let mut group: Vec<rigid::Member> = Vec::with_capacity(k);
        let mut refined = [0.0; rigid::MAX_MEMBERS];
        let all_drawn = |f: usize| members.iter().all(|&c| drawings[c][f].is_some());
        // A frame's members as drawn, their depth magnitudes and the user's bits (one buffer
        // each, refilled frame by frame).
        let (mut d, mut a, mut user) = (Vec::with_capacity(k), Vec::with_capacity(k), Vec::new());
        for (s, e) in runs(nf, all_drawn) {
            let len = e - s;
            let mut z = vec![0.0; len * k];
            let mut fixed = vec![None; len];
            let mut pats = vec![0usize; len];
            let mut prior = vec![[0.0; 2]; len];
            for f in s..e {
                d.clear();
                d.extend(members.iter().flat_map(|&c| drawings[c][f].map(|(_, q)| q)));
                a.clear();
                a.extend(
                    members
                        .iter()
                        .zip(&d)
                        .map(|(&c, q)| bone_depth(skel.bone_length(c), q.length()).0),
                );
                user.clear();
                user.extend(
                    members
                        .iter()
                        .map(|&c| frames[f].depth.get(c).copied().flatten()),
                );
                // Patterns: bit i set = member i on the other side of member 0.
                let mut best = (f64::INFINITY, 0usize, None);
                for m in 0..(1usize << (k - 1)) {
                    let sg = |i: usize| pattern_sign(m, i);
                    // The group sign the user's bits ask for (None: free), or a conflict.
                    let mut g: Option<f64> = None;
                    let mut ok = true;
                    for (i, u) in user.iter().enumerate() {
                        if let Some(u) = u {
                            let gi = u.sign() * sg(i);
                            if g.is_some_and(|g| g != gi) {
                                ok = false;
                            }
                            g = Some(gi);
                        }
                    }
                    if !ok {
                        continue;
                    }
                    let mut c = 0.0;
                    for i in 0..k {
                        for jn in i + 1..k {
                            let want = rest[i][jn] - d[i].dot(d[jn]);
                            let got = sg(i) * sg(jn) * a[i] * a[jn];
                            c += (got - want) * (got - want);
                        }
                    }
                    if c < best.0 {
                        best = (c, m, g);
                    }
                }
                let m = best.1;
                pats[f - s] = m;
                for i in 0..k {
                    z[(f - s) * k + i] = pattern_sign(m, i) * a[i];
                }
                // Their magnitudes refined together, as the pattern signs them (the inference's
                // course of the group's depths is then less noisy near the picture plane).
                if refine {
                    group.clear();
                    group.extend((0..k).map(|i| rigid::Member {
                        offset: offsets[i],
                        drawn: d[i],
                        z: z[(f - s) * k + i],
                        var: drawn_var(input, members[i], f, noise),
                    }));
                    if rigid::refine(&group, &mut refined) {
                        for (at, &zi) in z[(f - s) * k..(f - s + 1) * k].iter_mut().zip(&refined) {
                            if zi * *at >= 0.0 {
                                *at = zi;
                            }
                        }
                    }
                }
                fixed[f - s] = best.2.map(Depth::from_dz);
                // The group's mirror image, unless it is flat, is not a pose of it.
                if let Some(h) = &handed {
                    let v = h
                        .members
                        .map(|i| DVec3::new(d[i].x, d[i].y, z[(f - s) * k + i]));
                    prior[f - s] = h.costs(v);
                }
                if let Some(ff) = &feet_forward {
                    let foot = |t: usize| drawings.get(t)?.get(f).copied().flatten().map(|x| x.1);
                    let c = ff.costs(skel, &d, &z[(f - s) * k..(f - s + 1) * k], foot);
                    prior[f - s][0] += c[0];
                    prior[f - s][1] += c[1];
                }
            }
            if fixed.iter().all(|b| b.is_none()) {
                // A tie-break on top of the first frame's handedness.
                let want = rest_bit(skel, members[0]);
                prior[0][matches!(want, Depth::Near) as usize] += 1e-12;
            }
            if let Some(turns) = turns {
                // Stiff members (a chest's collar bones and neck on the pelvis's turn).
                for (i, &c) in members.iter().enumerate() {
                    let cos: Vec<Option<[f64; 2]>> = (s..e)
                        .map(|f| {
                            let dir = rest_dir(skel, c, turns[f]?);
                            let (_, q) = drawings[c][f]?;
                            // The group near: member 0 near, this one on its pattern's side.
                            Some(reading_cos(q, z[(f - s) * k + i], dir))
                        })
                        .collect();
                    stiff_prior(&mut prior, &cos, skel.bone_length(c), gain);
                    // A trunk member (a neck, a collar bone's start) hardly leans back.
                    if let Some((fw, c_rest)) = trunk.and_then(|t| Some((t.front, t.lean[c]?))) {
                        let r = skel.bone_length(c);
                        for f in s..e {
                            let (Some(rot), Some((_, q))) = (turns[f], drawings[c][f]) else {
                                continue;
                            };
                            let cf = reading_cos(q, z[(f - s) * k + i], rot * fw);
                            for side in 0..2 {
                                prior[f - s][side] += gain * r * r * trunk_cost(cf[side], c_rest);
                            }
                        }
                    }
                }
            }
            let (g, m) = infer(
                &z,
                k,
                None,
                1.0,
                OrderWeights::JERK,
                &fixed,
                &prior,
                margins,
            );
            let unit: f64 = members.iter().map(|&c| skel.bone_length(c).powi(2)).sum();
            for (f, m) in (s..e).zip(m.iter().flatten()) {
                margin[f] = m / unit.max(1e-300);
            }
            for f in s..e {
                let m = pats[f - s];
                for (i, &c) in members.iter().enumerate() {
                    // A bone in the picture plane has no side to be told: its own inference
                    // (and its rest side) decides; nor, after the run's first frame, does a
                    // loose group's member near it.
                    let (zi, r) = (z[(f - s) * k + i].abs(), skel.bone_length(c));
                    if zi <= 1e-6 * r || (loose && f > s && zi < LOOSE_GROUP_PLANE * r) {
                        continue;
                    }
                    out[c][f] = Some(Depth::from_dz(g[f - s].sign() * pattern_sign(m, i)));
                }
            }
        }
    }
    GroupHints { bits: out, margin }
}

/// How near the picture plane (depth over length) a member of a loose sibling group may be,
/// after the group's first frame, and still be told its side by the group. A group is loose when
/// it is reached through point joints ([`own_group`] does not hold) and is not the root's: a
/// shoulder girdle whose collar joints may turn a little (CMU's shrug), where a pelvis is one
/// bone. The products of the members' depths that the group's side pattern is read from are then
/// off by as much as those of two members near the plane are: a held-out run's collar bones were
/// given the wrong side for 15 frames with exact clicks (`docs/accuracy.md`, "Joints a hair off
/// their parent"). That run (four seeds, 1 px, first-frame bits): 46.3 to 44.0 mm (0.2: 45.3,
/// 0.4: 43.9); the accuracy benchmark's motions (ten seeds) 34.59 to 34.60 (0.2 and 0.4 the
/// same), no bits 39.75 to 39.76, exact clicks 7.13 both. Every group through point joints
/// loose, the root's too, did better on the benchmark (34.41 mm) but left a spine 0.2 of its
/// length off the plane to itself where the hips, far out of it, told its side through a rigid
/// pelvis.
const LOOSE_GROUP_PLANE: f64 = 0.3;

/// Above this misfit ([`pair_misfit`]) in a frame, beyond what the click noise explains, a rigid
/// pair is not rigid there.
const RIGID_MISFIT: f64 = 0.05;
/// A pair misfit in more than this share of the frames it is drawn in is not taken as rigid.
const RIGID_SHARE: f64 = 0.2;

/// The body frames: per joint with a rigid pair of bones ([`rigid_pair`]) and a sibling group,
/// its rotation from the rest pose in every frame where the pair is drawn, from the pair's 3D
/// vectors, their depths signed as their sibling group chose ([`sibling_hints`]; a bone without
/// a hint lies in the picture plane); none when the shot shows the pair not rigid.
struct BodyFrames {
    joints: Vec<usize>,
    pairs: Vec<(usize, usize)>,
    /// Per frame joint, the index of its sibling group.
    groups: Vec<usize>,
    rots: Vec<OnceLock<Option<Vec<Option<DMat3>>>>>,
}

impl BodyFrames {
    fn new(skel: &Skeleton, groups: &[usize]) -> BodyFrames {
        let mut out = BodyFrames {
            joints: Vec::new(),
            pairs: Vec::new(),
            groups: Vec::new(),
            rots: Vec::new(),
        };
        for (g, &a) in groups.iter().enumerate() {
            if let Some(pair) = rigid_pair(skel, a) {
                out.joints.push(a);
                out.pairs.push(pair);
                out.groups.push(g);
                out.rots.push(OnceLock::new());
            }
        }
        out
    }

    fn index(&self, joint: usize) -> Option<usize> {
        self.joints.iter().position(|&a| a == joint)
    }

    /// Works out frame `k` from its group's hints and its pair's drawings.
    fn work_out<'a>(
        &self,
        k: usize,
        input: &ShotInput,
        tracks: &Tracks,
        hints: &[Vec<Option<Depth>>],
        drawing: impl Fn(usize) -> &'a [Option<(DVec2, DVec2)>],
        noise_px: f64,
    ) {
        let skel = input.skeleton;
        let nf = input.frames.len();
        let pair = self.pairs[k];
        let (da, db) = (drawing(pair.0), drawing(pair.1));
        let (ra, rb) = (skel.bone_length(pair.0), skel.bone_length(pair.1));
        let drawn = |d: &[Option<(DVec2, DVec2)>], r: f64, f: usize| -> Option<(DVec2, f64)> {
            let (_, q) = d.get(f).copied().flatten()?;
            Some((q, bone_depth(r, q.length()).0))
        };
        // The noise left in the pair's smoothed drawings (per unit of ppu).
        let left = |c: usize| noise_px * (2.0 * variance_ratio(tracks.lam[c])).sqrt();
        let (left_a, left_b) = (left(pair.0), left(pair.1));
        let (mut n, mut bad) = (0usize, 0usize);
        let mut rots = vec![None; nf];
        for (f, slot) in rots.iter_mut().enumerate() {
            let (Some((qa, za)), Some((qb, zb))) = (drawn(da, ra, f), drawn(db, rb, f)) else {
                continue;
            };
            n += 1;
            // Beyond what the click noise explains (3 sigmas, relative as the misfit is).
            let bp = input.scales_at(f).bone_ppu(skel, pair.0);
            let tol = RIGID_MISFIT + 3.0 * (left_a * rb + left_b * ra) / (bp * ra * rb);
            if pair_misfit(skel, pair, qa, qb, za, zb) > tol {
                bad += 1;
            }
            let signed = |c: usize, q: DVec2, z: f64| {
                DVec3::new(q.x, q.y, hints[c][f].map_or(0.0, |d| d.sign() * z))
            };
            *slot = frame_rotation(skel, pair, signed(pair.0, qa, za), signed(pair.1, qb, zb));
        }
        let rigid = n > 0 && (bad as f64) <= RIGID_SHARE * n as f64;
        let _ = self.rots[k].set(rigid.then_some(rots));
    }

    /// The turns of the first of `candidates` that is rigid in this shot (their pieces done).
    fn first_of(&self, candidates: &[usize]) -> Option<Turns<'_>> {
        candidates
            .iter()
            .find_map(|&a| self.rots[self.index(a)?].get()?.as_deref())
    }
}

/// The bones of the sibling group at joint `p` ([`Skeleton::rigid_children`]), longest first (at
/// most 6; points have no side). Fewer than 2: no group.
fn sibling_members(skel: &Skeleton, p: usize) -> Vec<usize> {
    let mut members = skel.rigid_children(p);
    members.sort_by(|&a, &b| skel.bone_length(b).total_cmp(&skel.bone_length(a)));
    members.truncate(6);
    members
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A root-relative track clicked with 1 px of noise (variance 2 per coordinate).
    fn clicked(track: &[f64], rng: &mut crate::synth::Rng) -> Vec<f64> {
        track
            .iter()
            .map(|v| v + 2f64.sqrt() * rng.gauss())
            .collect()
    }

    #[test]
    fn a_tracks_motion_is_measured_near_its_own_when_the_noise_is_overestimated() {
        // A joint swinging 100 px at 24 fps (its second difference about 2 px), clicked with 1
        // px of noise (a relative track: variance 2 per coordinate); the solve assuming 1.2 px.
        let mut rng = crate::synth::Rng::new(5);
        let n = 400;
        let clean_x: Vec<f64> = (0..n).map(|i| 100.0 * (i as f64 * 0.15).sin()).collect();
        let clean_y: Vec<f64> = (0..n).map(|i| 60.0 * (i as f64 * 0.12).cos()).collect();
        let own = motion_power_one_frame(&clean_x, &clean_y, 1e-12);
        let xs = clicked(&clean_x, &mut rng);
        let ys = clicked(&clean_y, &mut rng);
        let high = 2.0 * 1.2 * 1.2;
        // Over one frame the motion is lost in the noise: what is left is the floor, and the
        // strength goes to its cap.
        let one = motion_power_one_frame(&xs, &ys, high);
        assert!(one < 0.1 * own, "{one} against {own}");
        // Over two frames it stands clear of it.
        let two = motion_power(&xs, &ys, high);
        assert!((0.5 * own..2.0 * own).contains(&two), "{two} against {own}");
    }

    #[test]
    fn a_track_drawn_on_twos_is_measured_by_its_steps() {
        // The swing of the test above, each drawing held for two frames and every frame clicked
        // on its own (1 px): two frames see a smooth motion, one frame the steps between
        // drawings, which smoothing them as noise would blur.
        let mut rng = crate::synth::Rng::new(6);
        let n = 400;
        let swing = |a: f64, w: f64, hold: usize| -> Vec<f64> {
            (0..n)
                .map(|i| a * ((i / hold * hold) as f64 * w).sin())
                .collect()
        };
        let xs = clicked(&swing(100.0, 0.15, 2), &mut rng);
        let ys = clicked(&swing(60.0, 0.12, 2), &mut rng);
        let one = motion_power_one_frame(&xs, &ys, 2.0);
        assert_eq!(motion_power(&xs, &ys, 2.0), one);
        // The same motion on ones: two frames' measure is kept.
        let xs = clicked(&swing(100.0, 0.15, 1), &mut rng);
        let ys = clicked(&vec![0.0; n], &mut rng);
        assert_ne!(
            motion_power(&xs, &ys, 2.0),
            motion_power_one_frame(&xs, &ys, 2.0)
        );
    }

    #[test]
    fn the_motion_over_two_frames_is_measured_per_frame() {
        // A parabola's second difference is the same at every frame: 2 a over one frame, 8 a
        // over two; the measure divides by 16 what two frames give. Exact data: no noise.
        let xs: Vec<f64> = (0..50).map(|i| 0.3 * (i * i) as f64).collect();
        let ys = vec![0.0; 50];
        let one = motion_power_one_frame(&xs, &ys, 1e-9);
        let two = motion_power(&xs, &ys, 1e-9);
        assert!((one - 0.5 * 0.36).abs() < 1e-6, "{one}");
        assert!((two - one).abs() < 1e-6, "{two} against {one}");
        // Too short for two frames' differences: over one.
        let short = [0.0, 1.0, 4.0, 9.0];
        assert_eq!(
            motion_power(&short, &short, 1e-9),
            motion_power_one_frame(&short, &short, 1e-9)
        );
    }

    #[test]
    fn priors_weigh_more_as_the_clicks_say_less() {
        // Exact clicks: a tie-breaker; 1 px on a 500 px figure: the benchmark's value, and so
        // is 2 px on a figure twice as large.
        assert_eq!(prior_gain(0.0, 500.0), PRIOR_GAIN_FLOOR);
        assert!((prior_gain(1.0, 500.0) - PRIOR_GAIN_AT_1PX).abs() < 1e-12);
        assert!((prior_gain(2.0, 1000.0) - PRIOR_GAIN_AT_1PX).abs() < 1e-12);
        assert!(prior_gain(0.5, 500.0) < prior_gain(1.0, 500.0));
        assert_eq!(prior_gain(50.0, 500.0), PRIOR_GAIN_CAP);
        // Nothing to go on: the 1 px value.
        assert!((prior_gain(1.0, f64::NAN) - PRIOR_GAIN_AT_1PX).abs() < 1e-12);
        assert!(prior_gain(f64::NAN, 500.0).is_finite());
    }

    #[test]
    fn a_stiff_bone_costs_for_readings_away_from_its_rest_direction() {
        // One reading keeps cos 0.95 with the rest direction all through, the other swings.
        let cos: Vec<Option<[f64; 2]>> = (0..50)
            .map(|f| Some([0.95, (f as f64 * 0.3).cos()]))
            .collect();
        let mut prior = vec![[0.0; 2]; 50];
        stiff_prior(&mut prior, &cos, 2.0, 1.0);
        // Only the pull toward the rest direction on the reading that keeps it.
        let pull = 4.0 * REST_PULL * 0.05;
        assert!(
            prior.iter().all(|p| (p[0] - pull).abs() < 1e-12),
            "{prior:?}"
        );
        assert!(prior.iter().any(|p| p[1] > 1.0), "{prior:?}");
        // A loose bone (both readings far from rest in some frames) gets nothing.
        let loose: Vec<Option<[f64; 2]>> = (0..50)
            .map(|f| Some([(f as f64 * 0.2).cos(), (f as f64 * 0.3).sin()]))
            .collect();
        let mut prior = vec![[0.0; 2]; 50];
        stiff_prior(&mut prior, &loose, 2.0, 1.0);
        assert!(prior.iter().all(|p| p == &[0.0, 0.0]));
    }

    #[test]
    fn of_two_readings_within_a_stiff_bones_slack_the_nearer_its_rest_direction_is_cheaper() {
        // A spine segment seen a little from above: its readings at cos 1.0 and 0.96 with the
        // rest direction, both within the slack of what it keeps.
        let cos: Vec<Option<[f64; 2]>> = (0..50).map(|_| Some([1.0, 0.96])).collect();
        let mut prior = vec![[0.0; 2]; 50];
        stiff_prior(&mut prior, &cos, 1.0, 1.0);
        assert!(prior.iter().all(|p| p[0] < p[1]), "{prior:?}");
    }
}
