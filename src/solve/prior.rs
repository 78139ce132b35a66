//! Joint-limit priors for the near/far inference: a knee bends backward, an elbow forward.
//!
//! A hinge's side is a direction in the rest pose (a plugin's `bend`, or found from the rest
//! pose of a human-like skeleton: [`hinges`]). To carry it to a frame of the shot, the clicks
//! must say how the body turned: the nearest ancestor with two bones rigid with each other and
//! far enough apart (the pelvis; a chest whose collar bones spread wide enough) has a rotation
//! that their 3D vectors fix
//! ([`frame_rotation`]); the upper bone's own swing away from its rest direction in that frame
//! then turns the side with it, without twist about the upper bone (a hip or shoulder twists
//! little, and its twist is not in the drawing). A reading of the lower bone that folds against
//! the side costs ([`hinge_side`]); a nearly straight joint costs nothing either way. A knee also
//! folds within a wedge about its side (the thigh's twist: [`Hinge::wedge`]); [`fold_costs`] is
//! what a hinge costs a lower bone's readings, which its upper bone's readings hear of too. The
//! same turns carry the body's forward direction (an upper arm or forearm hardly points behind
//! the body; a trunk bone hardly leans back: [`trunk_cost`]), a limb's outward direction (a
//! thigh hardly crosses under the body, an upper arm crosses only in front of the chest:
//! [`crossing_cost`]) and a stiff bone's rest direction ([`rest_dir`]). A rigid group that is
//! not flat also has a handedness its mirror image reverses ([`Handedness`]).

use glam::{DMat3, DVec2, DVec3};

use super::frame::bone_depth;
use crate::skeleton::Skeleton;

/// A hinge prior on one lower bone.
#[derive(Debug, Clone, PartialEq)]
pub struct Hinge {
    /// The hinge joint (a knee): the upper bone ends here.
    pub joint: usize,
    /// The lower bone's end joint (an ankle).
    pub lower: usize,
    /// The joints whose rigid bones may give the body's turn ([`rigid_pair`]), nearest first:
    /// the first that the shot shows rigid is used (motion capture skeletons often hang a
    /// shoulder or hip on a zero-length joint that turns on its own).
    pub frames: Vec<usize>,
    /// The side the lower bone folds toward, rest coordinates, unit.
    pub side: DVec3,
    /// The body's forward direction (rest coordinates, unit) when known: a shoulder hardly
    /// swings the upper arm behind the body, nor an elbow the forearm (a thigh's serves its
    /// outward direction).
    pub front: Option<DVec3>,
    /// Away from the body's middle at the upper bone's start (rest coordinates), when the body's
    /// forward and up are known: an upper bone hardly crosses under or through the body.
    pub outward: Option<Outward>,
    /// For a knee: the tangent of the widest angle its fold may turn from the side, as the
    /// thigh twists (a hip turns some 45 degrees; [`KNEE_WEDGE`]). `None` for an elbow: a
    /// shoulder twists the upper arm too far for a wedge to say anything.
    pub wedge: Option<f64>,
    /// For a knee: how far (sine) its rest pose already folds the lower bone across the side,
    /// which the wedge leaves free (a capture rig's thigh angled in from the hip to the knee
    /// above a shin that hangs straight down).
    pub rest_across: f64,
    /// For an elbow (any hinge but a knee): the cosine of the deepest fold it makes freely,
    /// negated ([`ELBOW_FOLD_FREE`]); a reading folding the lower bone further back along the
    /// upper one costs ([`fold_costs`]). `None` for a knee: a crouch folds it almost flat.
    pub fold_free: Option<f64>,
}

/// The outward direction of a limb ([`Hinge::outward`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outward {
    /// Unit, across the body's forward and up directions (rest coordinates).
    pub dir: DVec3,
    /// An arm crosses to the body's other side in front of the chest only (hugging, reaching
    /// across); a thigh does not cross far under the body at all.
    pub in_front_only: bool,
    /// The body's up (rest coordinates, unit).
    pub up: DVec3,
}

/// The two bones leaving `joint` ([`Skeleton::rigid_children`]) least in line, when they are at
/// least 30 degrees apart (a Mixamo chest's neck and collar bones all point up within 20 degrees
/// of each other: the turn about that direction, the chest's yaw, would be noise; the pelvis
/// below does better, 86 to 78 mm on the benchmark).
pub fn rigid_pair(skel: &Skeleton, joint: usize) -> Option<(usize, usize)> {
    let kids = skel.rigid_children(joint);
    let mut best: Option<(f64, usize, usize)> = None;
    for (i, &a) in kids.iter().enumerate() {
        for &b in &kids[i + 1..] {
            let (oa, ob) = (skel.joints[a].offset, skel.joints[b].offset);
            let s = oa.normalize().cross(ob.normalize()).length();
            if s > 0.5 && best.is_none_or(|t| s > t.0) {
                best = Some((s, a, b));
            }
        }
    }
    best.map(|(_, a, b)| (a, b))
}

/// The joints at or above `joint` with a [`rigid_pair`], nearest first.
fn frame_joints(skel: &Skeleton, joint: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut a = Some(joint);
    while let Some(j) = a {
        if rigid_pair(skel, j).is_some() {
            out.push(j);
        }
        a = skel.joints[j].parent;
    }
    out
}

/// How far two drawn bones of a rigid pair are from being rigid in one frame, relative to their
/// rest lengths: the product of their depths must be `o_a . o_b - d_a . d_b` (rest offsets o,
/// drawn vectors d), and its size is at most the product of their depth magnitudes `za`, `zb`.
pub fn pair_misfit(
    skel: &Skeleton,
    pair: (usize, usize),
    da: DVec2,
    db: DVec2,
    za: f64,
    zb: f64,
) -> f64 {
    let (oa, ob) = (skel.joints[pair.0].offset, skel.joints[pair.1].offset);
    let want = oa.dot(ob) - da.dot(db);
    let excess = (want.abs() - za * zb).max(0.0) / (oa.length() * ob.length());
    if excess.is_finite() {
        excess
    } else {
        0.0
    }
}

/// The hinge priors of a skeleton: its declared `bend`s; without any, those of a human-like rest
/// pose ([`found_hinges`]). The body's forward direction (for [`Hinge::front`]) comes from the
/// feet of such a rest pose in both cases.
pub fn hinges(skel: &Skeleton) -> Vec<Hinge> {
    let declared: Vec<(usize, DVec3)> = (0..skel.len())
        .filter_map(|j| skel.joints[j].bend.map(|b| (j, b)))
        .collect();
    // The body's forward comes from its feet either way (a plugin does not declare it).
    let (found, front) = found_hinges(skel);
    let sides = if declared.is_empty() { found } else { declared };
    let rest = skel.rest_positions();
    // The body's up: against its thighs (the upper bones of the hinges that fold backward).
    let up = front.and_then(|f| {
        let down: DVec3 = sides
            .iter()
            .filter(|(_, side)| side.dot(f) < 0.0)
            .map(|&(j, _)| skel.joints[j].offset.normalize_or_zero())
            .sum();
        let down = down - down.dot(f) * f;
        (down.length() > 0.0 && down.is_finite()).then(|| -down.normalize())
    });
    let mut out = Vec::new();
    for (j, side) in sides {
        let (Some(p), true) = (skel.joints[j].parent, side.is_finite()) else {
            continue;
        };
        if skel.bone_length(j) <= 0.0 || side.length() == 0.0 {
            continue;
        }
        let frames = frame_joints(skel, p);
        if frames.is_empty() {
            continue;
        }
        let outward = front.zip(up).and_then(|(f, u)| {
            let o = rest[p] - rest[0];
            let o = o - o.dot(f) * f - o.dot(u) * u;
            (o.length() > 1e-6 * skel.rest_span()).then(|| Outward {
                dir: o.normalize(),
                in_front_only: side.dot(f) > 0.0,
                up: u,
            })
        });
        let knee = front.is_some_and(|f| f.dot(side) < 0.0);
        for c in skel.children(j).filter(|&c| skel.bone_length(c) > 0.0) {
            let rest_across = if knee {
                let (u, l) = (
                    skel.joints[j].offset.normalize(),
                    skel.joints[c].offset.normalize(),
                );
                fold_across(u.dot(l), side.normalize().dot(l))
            } else {
                0.0
            };
            out.push(Hinge {
                rest_across,
                outward,
                wedge: knee.then_some(KNEE_WEDGE),
                fold_free: (!knee).then_some(ELBOW_FOLD_FREE),
                joint: j,
                lower: c,
                frames: frames.clone(),
                side: side.normalize(),
                front,
            });
        }
    }
    out
}

/// Knees and elbows of a human-like rest pose (a motion capture skeleton declares none): a leg
/// is two long bones in line (thigh, shin) from near the root to the figure's end along the
/// shin, with a foot across the shin or nothing long below; knees fold backward. The body's
/// forward direction is that of the feet; a skeleton without feet (its toes only an End Site,
/// which is not a joint) takes it across the legs' spread, toward the side their names or the
/// rest pose's knee bend say ([`footless_forward`]). An arm is two long bones in line, across
/// the forward direction (a T-pose, an A-pose or hanging), with nothing branching below (a spine
/// has a chest); elbows fold forward. Nothing when no leg is found or the forward is not known.
pub fn found_hinges(skel: &Skeleton) -> (Vec<(usize, DVec3)>, Option<DVec3>) {
    let span = skel.rest_span();
    if span.is_nan() || span <= 0.0 {
        return (Vec::new(), None);
    }
    let long = long_bones(skel, span);
    let in_line = |a: DVec3, b: DVec3| a.normalize().dot(b.normalize()) > 0.8;
    let rest = skel.rest_positions();
    let mut found: Vec<Leg> = Vec::new();
    for k in 1..skel.len() {
        // A thigh starts near the root (an ear, a neck or an arm does not).
        let start = skel.joints[k].parent.map_or(rest[0], |p| rest[p]);
        if !long(k) || (start - rest[0]).length() > 0.2 * span {
            continue;
        }
        for c in skel.children(k).filter(|&c| long(c)) {
            let (u, l) = (skel.joints[k].offset, skel.joints[c].offset);
            if !in_line(u, l) {
                continue;
            }
            let ln = l.normalize();
            // A leg reaches (nearly) the end of the figure along its shin (a spine's segment
            // does not reach the head).
            let reach = rest
                .iter()
                .map(|q| q.dot(ln))
                .fold(f64::NEG_INFINITY, f64::max);
            if rest[c].dot(ln) < reach - 0.15 * span {
                continue;
            }
            let foot = foot_below(skel, c, long).map(|t| {
                let ft = skel.joints[t].offset;
                (ft - ft.dot(ln) * ln).normalize()
            });
            // Below the knee, the shin and its foot end the chain (a collar bone's "foot", the
            // upper arm, goes on to the forearm).
            if foot.is_none() && skel.children(c).any(long) {
                continue;
            }
            let below = (rest[c] - rest[0]).dot(ln);
            found.push(Leg {
                knee: k,
                shin: ln,
                foot,
                below,
            });
        }
    }
    // The legs: the most knees with shins (and feet) alike (both legs; arms point apart; a
    // chest's collar bones leave one joint), then the lowest.
    let alike = |a: &Leg, b: &Leg| {
        a.shin.dot(b.shin) > 0.6 && a.foot.zip(b.foot).is_none_or(|(x, y)| x.dot(y) > 0.7)
    };
    let score = |x: &Leg| {
        let mut knees: Vec<usize> = found
            .iter()
            .filter(|y| alike(x, y))
            .map(|y| y.knee)
            .collect();
        knees.sort_unstable();
        knees.dedup();
        let feet = found
            .iter()
            .filter(|y| alike(x, y) && y.foot.is_some())
            .count();
        let below: f64 = found.iter().filter(|y| alike(x, y)).map(|y| y.below).sum();
        (knees.len(), feet, below)
    };
    let Some(best) = found.iter().max_by(|a, b| {
        let (sa, sb) = (score(a), score(b));
        sa.0.cmp(&sb.0)
            .then(sa.1.cmp(&sb.1))
            .then(sa.2.total_cmp(&sb.2))
    }) else {
        return (Vec::new(), None);
    };
    // Arms hanging down beside the legs may be alike too: the legs reach lowest.
    let lowest = found
        .iter()
        .filter(|y| alike(best, y))
        .map(|y| y.below)
        .fold(f64::NEG_INFINITY, f64::max);
    let legs: Vec<&Leg> = found
        .iter()
        .filter(|y| alike(best, y) && y.below >= 0.5 * lowest)
        .collect();
    let mut knees: Vec<usize> = legs.iter().map(|l| l.knee).collect();
    knees.dedup();
    let feet = legs.iter().filter_map(|l| l.foot).sum::<DVec3>();
    let forward = if feet.length() > 0.0 {
        Some(feet)
    } else {
        footless_forward(skel, &knees)
    };
    let Some(forward) = forward.filter(|f| f.length() > 0.0 && f.is_finite()) else {
        return (Vec::new(), None);
    };
    let forward = forward.normalize();
    let mut out: Vec<(usize, DVec3)> = Vec::new();
    for &k in &knees {
        if !out.iter().any(|o| o.0 == k) {
            out.push((k, -forward));
        }
    }
    // The body's up: against the thighs.
    let up = -knees
        .iter()
        .map(|&k| skel.joints[k].offset.normalize())
        .sum::<DVec3>()
        .normalize_or_zero();
    // Below an arm's elbow nothing branches into long bones (a torso does).
    let branches = |j: usize| skel.children(j).filter(|&c| long(c)).count() >= 2;
    let leaf_chain = |w: usize| !(0..skel.len()).any(|k| skel.is_descendant(k, w) && branches(k));
    // (elbow, the arm's length across it)
    let mut arms: Vec<(usize, f64)> = Vec::new();
    for e in 1..skel.len() {
        if !long(e) || out.iter().any(|o| o.0 == e) {
            continue;
        }
        let u = skel.joints[e].offset;
        // Across forward, and not up the body (a neck and head are not an arm).
        if u.normalize().dot(forward).abs() >= 0.4 || u.normalize().dot(up) > 0.7 {
            continue;
        }
        let lower = skel
            .children(e)
            .filter(|&w| long(w) && in_line(u, skel.joints[w].offset) && leaf_chain(w))
            .map(|w| skel.bone_length(w))
            .fold(0.0, f64::max);
        if lower > 0.0 {
            arms.push((e, skel.bone_length(e) + lower));
        }
    }
    // One hinge per chain: a knee, else the pair of bones led by the chain's longest (the upper
    // arm and forearm, not the collar bone and upper arm, nor the forearm and a long hand),
    // then the longer pair. A motion capture T-pose has the collar bone, upper arm and forearm
    // in line, and its collar bone may be longer than its forearm (CMU's: 3.66, 4.87 and 3.36),
    // so the longer pair alone would take the shoulder for the elbow.
    let related =
        |a: usize, b: usize| a != b && (skel.is_descendant(a, b) || skel.is_descendant(b, a));
    let key = |e: usize, len: f64| (skel.bone_length(e), len);
    for &(e, len) in &arms {
        let beaten = out.iter().any(|&(k, _)| related(e, k))
            || arms
                .iter()
                .any(|&(o, l)| related(e, o) && key(o, l) > key(e, len));
        if !beaten {
            out.push((e, forward));
        }
    }
    (out, Some(forward))
}

/// Whether a bone (by end joint) is long, for [`found_hinges`]: at least 0.08 of the rest pose's
/// `span` (a limb's bone, not a hand's, a foot's toe or a zero-length joint).
fn long_bones(skel: &Skeleton, span: f64) -> impl Fn(usize) -> bool + Copy + '_ {
    move |j| skel.bone_length(j) >= 0.08 * span
}

/// The foot below the ankle at the end of the shin `ankle` (the bone ending there), when there
/// is one: a fair part of the shin's length, across it (not a thumb, nor the shin's own line),
/// ending the chain (no `long` bone below it).
fn foot_below(skel: &Skeleton, ankle: usize, long: impl Fn(usize) -> bool) -> Option<usize> {
    let shin = skel.joints[ankle].offset;
    let ln = shin.normalize_or_zero();
    skel.children(ankle).find(|&t| {
        let ft = skel.joints[t].offset;
        let across = ft - ft.dot(ln) * ln;
        skel.bone_length(t) >= 0.25 * shin.length()
            && ft.normalize().dot(ln).abs() < 0.7
            && across.length() > 0.0
            && !skel.children(t).any(&long)
    })
}

/// A leg found by [`found_hinges`]: the knee, the shin's rest direction (unit), the foot's
/// direction across the shin (unit) when there is a foot, and how far below the root the
/// ankle is along the shin.
struct Leg {
    knee: usize,
    shin: DVec3,
    foot: Option<DVec3>,
    below: f64,
}

/// Which side a joint's name puts it on: `Some(true)` for left (`LeftUpLeg`, `left_knee`,
/// `LKnee`, `L_Hip`), `Some(false)` for right, `None` when the name does not say.
pub fn named_left(name: &str) -> Option<bool> {
    let lower = name.to_lowercase();
    match (lower.contains("left"), lower.contains("right")) {
        (true, false) => return Some(true),
        (false, true) => return Some(false),
        (true, true) => return None,
        (false, false) => {}
    }
    let letter = |c: char| -> Option<bool> {
        match c {
            'L' | 'l' => Some(true),
            'R' | 'r' => Some(false),
            _ => None,
        }
    };
    let chars: Vec<char> = name.chars().collect();
    // A side letter standing alone at the start (`LKnee`, `L_Hip`, `l.knee`) or the end
    // (`Knee_L`, `knee.r`).
    let starts = chars.len() >= 2
        && (chars[1].is_uppercase() || !chars[1].is_alphanumeric())
        && chars[0].is_alphabetic();
    let ends = chars.len() >= 2 && !chars[chars.len() - 2].is_alphanumeric();
    match (
        starts.then(|| letter(chars[0])).flatten(),
        ends.then(|| letter(chars[chars.len() - 1])).flatten(),
    ) {
        (Some(a), None) | (None, Some(a)) => Some(a),
        (Some(a), Some(b)) if a == b => Some(a),
        _ => None,
    }
}

/// The body's forward for legs without feet: across the two legs' spread (their knees) and up
/// (against the thighs), toward the side the names say (forward is left across up in
/// right-handed coordinates, as BVH, glTF and the plugins use: a figure facing +z with y up has
/// its left at +x), else toward the side both knees bend to in the rest pose (a knee folds
/// backward, so a bent one's ankle lies behind the thigh's line).
fn footless_forward(skel: &Skeleton, knees: &[usize]) -> Option<DVec3> {
    let (&a, &b) = (knees.first()?, knees.last()?);
    let rest = skel.rest_positions();
    let up = -(skel.joints[a].offset.normalize() + skel.joints[b].offset.normalize());
    let axis = (rest[a] - rest[b]).cross(up).normalize_or_zero();
    let side = |k: usize| {
        let mut j = Some(k);
        while let Some(i) = j {
            if let Some(s) = named_left(skel.name(i)) {
                return Some(s);
            }
            j = skel.joints[i].parent;
        }
        None
    };
    let named = match (side(a), side(b)) {
        (Some(true), Some(false)) => Some(1.0),
        (Some(false), Some(true)) => Some(-1.0),
        _ => None,
    };
    let bent = || {
        let mut sum = 0.0;
        for &k in knees {
            let u = skel.joints[k].offset.normalize();
            for c in skel.children(k).filter(|&c| skel.bone_length(c) > 0.0) {
                let l = skel.joints[c].offset;
                let across = l - l.dot(u) * u;
                // Bent by more than about 2 degrees, every knee the same way.
                let s = -across.dot(axis) / l.length();
                if s.abs() < 0.035 || (sum != 0.0 && s * sum < 0.0) {
                    return None;
                }
                sum += s;
            }
        }
        (sum != 0.0).then(|| sum.signum())
    };
    let sign = named.or_else(bent)?;
    (axis != DVec3::ZERO && a != b).then(|| sign * axis)
}

/// The rotation from the rest pose of a joint's [`rigid_pair`] of bones to their 3D vectors
/// `a`, `b` in a frame, fitted to both alike: the frame of their directions' sum and difference
/// (at right angles for unit vectors) taken to the same frame of their rest directions. `None`
/// when they are in line or one is zero.
pub fn frame_rotation(skel: &Skeleton, pair: (usize, usize), a: DVec3, b: DVec3) -> Option<DMat3> {
    let frame = |p: DVec3, q: DVec3| -> Option<DMat3> {
        let (p, q) = (p.normalize_or_zero(), q.normalize_or_zero());
        let e1 = (p + q).normalize_or_zero();
        let e2 = (p - q).normalize_or_zero();
        if e1 == DVec3::ZERO || e2 == DVec3::ZERO {
            return None;
        }
        Some(DMat3::from_cols(e1, e2, e1.cross(e2)))
    };
    let rest = frame(skel.joints[pair.0].offset, skel.joints[pair.1].offset)?;
    let r = frame(a, b)? * rest.transpose();
    r.is_finite().then_some(r)
}

/// A hinge carried to a frame by the body's turn ([`hinge_side`]): the upper bone's rest
/// direction (unit, or zero) and the side, both turned. Worked out once per frame for every
/// reading of the upper bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeTurn {
    from: DVec3,
    side: DVec3,
}

impl HingeTurn {
    pub fn new(skel: &Skeleton, hinge: &Hinge, rot: DMat3) -> HingeTurn {
        HingeTurn {
            from: (rot * skel.joints[hinge.joint].offset).normalize_or_zero(),
            side: rot * hinge.side,
        }
    }

    /// The hinge's side across the upper bone whose direction is the unit (or zero) `u`: the
    /// turned side swung the shortest way from the rest direction to `u` (Rodrigues' formula
    /// without angles; unswung when the two are opposite or either is zero), without its part
    /// along `u`.
    pub fn side_for(&self, u: DVec3) -> DVec3 {
        let (a, v) = (self.from, self.side);
        let c = a.dot(u);
        let s = if c <= -1.0 + 1e-12 || a == DVec3::ZERO || u == DVec3::ZERO {
            v
        } else {
            let k = a.cross(u);
            let kv = k.cross(v);
            v + kv + k.cross(kv) / (1.0 + c)
        };
        s - s.dot(u) * u
    }

    /// The cosine of the upper bone's swing (unit or zero `u`) from its turned rest direction.
    pub fn swing_cos(&self, u: DVec3) -> f64 {
        self.from.dot(u)
    }

    /// [`fold_costs`] of the two readings of `hinge`'s lower bone drawn `q` with depth magnitude
    /// `a`, the upper bone `upper` in this frame, at the prior gain `gain`: the side and the
    /// swing worked out for `upper` here.
    pub fn fold_costs(&self, hinge: &Hinge, q: DVec2, a: f64, upper: DVec3, gain: f64) -> [f64; 2] {
        let u = upper.normalize_or_zero();
        fold_costs(
            hinge,
            q,
            a,
            upper,
            self.side_for(u),
            self.swing_cos(u),
            gain,
        )
    }
}

/// The hinge's side in a frame, across the upper bone: a reading `l` of the lower bone folds
/// toward it by `l^ . side` (the sine of the fold angle, negative the wrong way). `upper` is the
/// upper bone in this frame, `rot` the frame joint's rotation from the rest pose.
pub fn hinge_side(skel: &Skeleton, hinge: &Hinge, rot: DMat3, upper: DVec3) -> DVec3 {
    HingeTurn::new(skel, hinge, rot).side_for(upper.normalize_or_zero())
}

/// The cosines with `w` of a bone's two readings: drawn `q` (picture plane), depth magnitude
/// `a`, near (+a) and far (-a); `w` need not be a unit vector.
pub fn reading_cos(q: DVec2, a: f64, w: DVec3) -> [f64; 2] {
    let n = (q.length_squared() + a * a).sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return [0.0; 2];
    }
    let xy = q.x * w.x + q.y * w.y;
    [(xy + a * w.z) / n, (xy - a * w.z) / n]
}

/// The cost of a reading whose cosine (or sine) with the side it should be on is `c`: the square
/// of how far it is on the other side beyond `margin`.
pub fn wrong_side_cost(c: f64, margin: f64) -> f64 {
    let v = (-c - margin).max(0.0);
    if v.is_finite() {
        v * v
    } else {
        0.0
    }
}

/// Weight of the prior that a thigh does not cross under the body ([`wrong_side_cost`] of its
/// cosine with the leg's outward direction), as the hinge prior's. On the accuracy benchmark (16
/// December, ten seeds, first-frame bits, 1 px, the arms' prior off): none 63.7 mm; weight 1
/// 61.2, 3 60.2 (margin 0.3), 10 60.1 (margin 0.3), 10 60.1 (margin 0.35).
pub const LEG_OUT_WEIGHT: f64 = 10.0;
/// How far across (cosine with the outward direction) a thigh may swing for free: a hip adducts
/// some 20 degrees (the benchmark's walks reach 0.39 in 28 frames of 8000).
pub const LEG_OUT_MARGIN: f64 = 0.35;
/// Weight of the prior that an upper arm does not cross to the body's other side behind the
/// front of the chest (through the torso), as the hinge prior's. On the benchmark as
/// [`LEG_OUT_WEIGHT`], with the legs' prior on: none 60.2 mm, 1 52.3, 3 52.2, 10 52.2.
pub const ARM_OUT_WEIGHT: f64 = 3.0;
/// How far across an upper arm may point for free anywhere (the motions' arms: 0.21 at most
/// unless in front of the chest).
pub const ARM_OUT_MARGIN: f64 = 0.2;
/// An upper arm whose cosine with the forward direction is at least this is in front of the
/// chest, free to cross (reaching across, hugging); below [`ARM_CROSS_COSTS`] the prior is whole.
pub const ARM_CROSS_FREE: f64 = 0.5;
/// See [`ARM_CROSS_FREE`].
pub const ARM_CROSS_COSTS: f64 = 0.2;

/// Weight of a hinge prior's cost (the squared sine of a fold to the wrong side beyond
/// [`HINGE_MARGIN`], times the bone's squared length) against the squared jerk of the depth.
pub const HINGE_WEIGHT: f64 = 1.0;
/// How far (sine of the angle) a lower bone may fold to the wrong side for free: the hinge's
/// side is carried to the frame without the upper bone's twist, and a real elbow has some.
pub const HINGE_MARGIN: f64 = 0.15;

/// What a hinge's prior costs the two readings (near: depth `+a`, far: `-a`) of its lower bone
/// drawn `q`, with the upper bone `upper`, the hinge's side in this frame `side`
/// ([`hinge_side`]) and the cosine of the upper bone's swing from its rest direction `swing`
/// ([`HingeTurn::swing_cos`]; it widens a knee's wedge, [`WEDGE_SWING`]), at the prior gain
/// `gain` ([`crate::solve::temporal::prior_gain`]), before the bone's squared length: a fold to
/// the wrong side beyond [`HINGE_MARGIN`]; for a knee, a fold out of its wedge
/// ([`Hinge::wedge`]: the fold's part across the side, less the rest pose's own
/// ([`Hinge::rest_across`]), beyond the wedge's tangent times its part along it, and
/// [`WEDGE_MARGIN`], squared, times [`WEDGE_WEIGHT`]); for an elbow, a fold deeper
/// than [`Hinge::fold_free`] (the cosine's excess, squared, times [`FOLD_WEIGHT`], at a gain of
/// at least [`FOLD_GAIN_FLOOR`]).
pub fn fold_costs(
    hinge: &Hinge,
    q: DVec2,
    a: f64,
    upper: DVec3,
    side: DVec3,
    swing: f64,
    gain: f64,
) -> [f64; 2] {
    let n = (q.length_squared() + a * a).sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return [0.0; 2];
    }
    // Both readings' cosines with the side (as [`reading_cos`]) and, for a wedge, with the upper
    // bone and the unit side: the fold across the side is what the two leave of a unit vector
    // (the side is across the upper bone).
    let dots = |w: DVec3| {
        let xy = q.x * w.x + q.y * w.y;
        [(xy + a * w.z) / n, (xy - a * w.z) / n]
    };
    let c = dots(side);
    let cu = dots(upper.normalize_or_zero());
    let mut out = c.map(|c| HINGE_WEIGHT * wrong_side_cost(c, HINGE_MARGIN));
    if let Some(tan) = hinge.wedge {
        // The twist the side is carried without shows more the further the thigh swings.
        let tan = tan * (1.0 + WEDGE_SWING * (1.0 - swing).max(0.0));
        let cs = dots(side.normalize_or_zero());
        for k in 0..2 {
            let across = fold_across(cu[k], cs[k]);
            out[k] += wedge_cost((across - hinge.rest_across).max(0.0), cs[k], tan);
        }
    }
    let mut out = out.map(|c| gain * c);
    if let Some(free) = hinge.fold_free {
        // How far the reading folds the lower bone back along the upper one, weighed as if the
        // clicks were noisy however exact they are.
        for k in 0..2 {
            out[k] += gain.max(FOLD_GAIN_FLOOR) * FOLD_WEIGHT * wrong_side_cost(cu[k], free);
        }
    }
    out
}

/// [`Hinge::fold_free`] of an elbow: a fold of 143 degrees (cosine -0.8) is free, a deeper one
/// costs. An elbow flexes some 145 degrees at most (the forearm meets the upper arm); the
/// motions' elbows fold 131 degrees at the most (a dab: the face in the elbow). The reading it
/// rules out is the mirror image of a straight arm swinging out of the picture plane: the
/// forearm folded back by twice the arm's angle to the plane, which the hinge's side does not
/// catch when the fold is across it (an arm swung sideways seen from the side). On the accuracy
/// benchmark (17 December, ten seeds, first-frame bits, 1 px): none 37.07 mm; weight 3 and a
/// cosine of -0.8 36.18, the jumping jacks seen from the side 47.9 to 26.6 and the dab from 135
/// degrees 31.9 to 29.1 (six seeds), no motion and view worse; weight 30 at -0.7, -0.8, -0.85:
/// 35.97, 36.02, 36.17, but then a forearm whose upper arm is read mirrored (crossing in front
/// of the chest) follows it behind the body rather than fold a little past the limit. Freer (a
/// cosine of -0.5, -0.3) breaks the dab seen from the side (40.6 to 57.6 at -0.3); knees too, the
/// held-out crouch (25.0 to 45 mm).
pub const ELBOW_FOLD_FREE: f64 = 0.8;
/// Weight of an elbow's fold beyond [`ELBOW_FOLD_FREE`] ([`fold_costs`]), as the hinge prior's.
pub const FOLD_WEIGHT: f64 = 3.0;
/// The least prior gain ([`crate::solve::temporal::prior_gain`]) the fold limit is weighed at:
/// an anatomical limit, not a tie-breaker, even with exact clicks (first-frame bits, seed 1:
/// 8.13 to 7.14 mm, the jumping jacks seen from the side 30.0 to 2.2, the dab from the front
/// 21.6 to 18.9; the held-out crouch 0.00 both). At 1 and 0.5 px the gain is above it (12,
/// 4.2).
pub const FOLD_GAIN_FLOOR: f64 = 3.0;

/// [`Hinge::wedge`] of a knee: 45 degrees. Motion capture knees fold within 43 degrees of the
/// side carried without twist (the benchmark's three motions, folds over 11 degrees: 99 % within
/// 36); of the knees' wrong readings, half fold further than 47. On the accuracy benchmark (16
/// December, ten seeds, first-frame bits, 1 px): none 52.2 mm; 45 degrees, weight 10, margin 0.1
/// 48.9 (35 degrees 48.5, 56 degrees 49.5; weight 1 49.8, 3 49.4, 30 48.8).
pub const KNEE_WEDGE: f64 = 1.0;
/// How much wider a knee's wedge grows as its thigh swings from its rest direction: its tangent
/// times `1 + WEDGE_SWING (1 - cos swing)`, 56 degrees at a right angle. The side is carried
/// along the shortest swing, without the hip's twist, and the twist that takes (for one real
/// hip rotation) grows with the swing: a deep crouch with the thighs spread folds the knees 57
/// degrees off the carried side (a held-out motion capture file: 48.7 to 45.7 mm, ten seeds at 1
/// px; the benchmark's three motions 40.05 to 40.23; 1, 2 or 4 in place of 0.5: 45.7 and 40.3,
/// 40.4, 40.7).
pub const WEDGE_SWING: f64 = 0.5;
/// Weight of a knee's fold out of its wedge ([`fold_costs`]), as the hinge prior's.
pub const WEDGE_WEIGHT: f64 = 10.0;
/// How far (sine) a knee may fold beyond its wedge for free.
pub const WEDGE_MARGIN: f64 = 0.1;

/// How far (sine) a lower bone folds across its hinge's side, from its cosines with the upper
/// bone `cu` and with the side `cs` (a unit side across the upper bone): what the two leave of
/// a unit vector.
fn fold_across(cu: f64, cs: f64) -> f64 {
    (1.0 - cu * cu - cs * cs).max(0.0).sqrt()
}

/// What a fold whose parts across and along a knee's side are `across`, `along` (sines) costs
/// for leaving the wedge of tangent `tan` ([`fold_costs`]).
fn wedge_cost(across: f64, along: f64, tan: f64) -> f64 {
    let v = (across - tan * along.max(0.0) - WEDGE_MARGIN).max(0.0);
    if v.is_finite() {
        WEDGE_WEIGHT * v * v
    } else {
        0.0
    }
}

/// A skeleton's trunk ([`trunk_bones`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Trunk {
    /// The body's forward direction (rest coordinates, unit).
    pub front: DVec3,
    /// Per bone (by end joint), for a trunk bone, its rest direction's cosine with `front`: its
    /// rest lean, which [`trunk_cost`] measures a reading's against.
    pub lean: Vec<Option<f64>>,
}

/// The trunk's bones: those leaving a joint above an arm's hinge whose rest direction is up
/// (within 45 degrees; a spine segment, a neck, the start of a collar bone). A trunk bends
/// forward a long way but backward little ([`trunk_cost`]). `None` when the hinges do not give
/// the body's forward and up.
pub fn trunk_bones(skel: &Skeleton, hinges: &[Hinge]) -> Option<Trunk> {
    let front = hinges.iter().find_map(|h| h.front)?;
    let up = hinges.iter().find_map(|h| h.outward.map(|o| o.up))?;
    let elbows: Vec<usize> = hinges
        .iter()
        .filter(|h| h.outward.is_some_and(|o| o.in_front_only))
        .map(|h| h.joint)
        .collect();
    let lean = (0..skel.len())
        .map(|c| {
            let p = skel.joints[c].parent?;
            let above = elbows.iter().any(|&e| e != p && skel.is_descendant(e, p));
            let dir = skel.joints[c].offset.normalize_or_zero();
            (above && dir.dot(up) > std::f64::consts::FRAC_1_SQRT_2).then(|| dir.dot(front))
        })
        .collect();
    Some(Trunk { front, lean })
}

/// How far (cosine with the forward direction, against the rest pose's) a trunk bone may lean
/// back for free: some 30 degrees. The benchmark's spines lean back at most 0.26 from their rest
/// lean; mirrored readings of a hunched zombie's chest lean back by more than 1.
pub const TRUNK_MARGIN: f64 = 0.5;
/// Weight of a trunk bone's cost for leaning back beyond [`TRUNK_MARGIN`], as the hinge prior's.
/// On the accuracy benchmark (16 December, ten seeds, first-frame bits, 1 px): none 45.1 mm;
/// weight 1 43.3 (weights 0.3 and 3 the same; margins 0.3 43.0, 0.7 43.5); 2 px 65.7 to 64.3;
/// exact clicks unchanged (8.8).
pub const TRUNK_WEIGHT: f64 = 1.0;

/// The cost (before the bone's squared length and the prior gain) of a trunk bone's reading whose
/// cosine with the forward direction is `c` where its rest direction's is `c_rest`.
pub fn trunk_cost(c: f64, c_rest: f64) -> f64 {
    TRUNK_WEIGHT * wrong_side_cost(c - c_rest, TRUNK_MARGIN)
}

/// The cost (before the bone's squared length and the prior gain) of an upper bone's reading
/// whose cosines with the limb's outward direction and the body's forward are `c_out` and
/// `c_front`: a thigh pointing across under the body beyond [`LEG_OUT_MARGIN`]; an upper arm
/// pointing across beyond [`ARM_OUT_MARGIN`] while not in front of the chest (through the torso).
pub fn crossing_cost(outward: &Outward, c_out: f64, c_front: f64) -> f64 {
    if outward.in_front_only {
        let behind = (ARM_CROSS_FREE - c_front) / (ARM_CROSS_FREE - ARM_CROSS_COSTS);
        ARM_OUT_WEIGHT * behind.clamp(0.0, 1.0) * wrong_side_cost(c_out, ARM_OUT_MARGIN)
    } else {
        LEG_OUT_WEIGHT * wrong_side_cost(c_out, LEG_OUT_MARGIN)
    }
}

/// The joints whose frame may carry bone `j`'s rest direction ([`frame_joints`] from its start,
/// leaving out those it is itself a rigid bone of: there its sibling group decides).
pub fn rest_frames(skel: &Skeleton, j: usize) -> Vec<usize> {
    let Some(p) = skel.joints[j].parent else {
        return Vec::new();
    };
    frame_joints(skel, p)
        .into_iter()
        .filter(|&a| !skel.rigid_children(a).contains(&j))
        .collect()
}

/// Bone `j`'s rest direction carried to a frame by the body's turn `rot` (unit).
pub fn rest_dir(skel: &Skeleton, j: usize, rot: DMat3) -> DVec3 {
    (rot * skel.joints[j].offset).normalize_or_zero()
}

/// The handedness of a rigid sibling group: three of its bones whose rest offsets are not in one
/// plane keep the sign of their triple product under every rotation, and the group's mirror image
/// through the picture plane (every depth negated) reverses it. So the mirror of a group that is
/// not flat is not a pose of it at all, whatever the drawing; of a flat group it is (its triple
/// product is 0 and both readings cost alike). A fact of rigid bodies, not a preference of poses:
/// it decides a group's side when its members pass the picture plane one after another (a pelvis
/// turning round), where the depths alone read a turn back as well as a turn through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handedness {
    /// The members (indices into the group) of the triple furthest from flat.
    pub members: [usize; 3],
    /// Their rest triple product over the product of their lengths.
    rest: f64,
    /// The product of their lengths.
    volume: f64,
}

impl Handedness {
    /// The triple of `offsets` (a group's rest offsets) furthest from flat; `None` with fewer
    /// than three, or when every triple is flat.
    pub fn new(offsets: &[DVec3]) -> Option<Handedness> {
        let k = offsets.len();
        let mut best: Option<Handedness> = None;
        for a in 0..k {
            for b in a + 1..k {
                for c in b + 1..k {
                    let (oa, ob, oc) = (offsets[a], offsets[b], offsets[c]);
                    let volume = oa.length() * ob.length() * oc.length();
                    if !(volume > 0.0 && volume.is_finite()) {
                        continue;
                    }
                    let rest = oa.dot(ob.cross(oc)) / volume;
                    if rest != 0.0 && best.is_none_or(|h| rest.abs() > h.rest.abs()) {
                        best = Some(Handedness {
                            members: [a, b, c],
                            rest,
                            volume,
                        });
                    }
                }
            }
        }
        best
    }

    /// The costs of the two readings of the group, `v` its three members' 3D vectors in the
    /// first reading (the second negates their depths): the squared misfit of the triple product
    /// (relative to the lengths' product), times [`HANDED_WEIGHT`] and the square of the
    /// geometric mean of their lengths (the unit of the inference's costs).
    pub fn costs(&self, v: [DVec3; 3]) -> [f64; 2] {
        let t = v[0].dot(v[1].cross(v[2])) / self.volume;
        let unit = HANDED_WEIGHT * self.volume.cbrt().powi(2);
        [
            unit * (t - self.rest).powi(2),
            unit * (t + self.rest).powi(2),
        ]
    }
}

/// Weight of [`Handedness`] (the cost's difference between the readings is 4 times it, the
/// rest and drawn triple products and the squared length). On the accuracy benchmark (ten
/// seeds, 1 px, first-frame bits; 42.9 mm without) 39.7 mm; with the groups flatter than 0.1
/// left out, 0.3, 3 and 30 all gave 40.3: where it tells at all it tells clearly.
pub const HANDED_WEIGHT: f64 = 3.0;

/// The feet of a skeleton's legs: below each knee's ankle (a [`Hinge`] with a wedge), the foot
/// [`found_hinges`] takes the body's forward from.
pub fn feet(skel: &Skeleton, hinges: &[Hinge]) -> Vec<usize> {
    let long = long_bones(skel, skel.rest_span());
    hinges
        .iter()
        .filter(|h| h.wedge.is_some())
        .filter_map(|h| foot_below(skel, h.lower, long))
        .collect()
}

/// What the feet say of a rigid group's side. A pelvis whose hips and spine leave the root in
/// one plane (the human and cartoon plugins', many capture skeletons') has no [`Handedness`]:
/// its mirror image through the picture plane is a pose of it too, turned the other way, so a
/// body turning round is read as turning back as readily as through; a pelvis nearly flat has
/// a handedness that tells little. The two readings' forward directions (the rest forward
/// carried by each reading's turn) have opposite parts in the picture, and the feet below point
/// forward: a reading costs when neither of a foot's own two readings points its way
/// ([`wrong_side_cost`] of the better cosine, at [`FEET_MARGIN`]). Seen from the front or the
/// back the forward is along the line of sight and both readings agree with the feet alike;
/// from the side they tell. A group with a clear handedness hears nothing new from its feet.
#[derive(Debug, Clone, PartialEq)]
pub struct FeetForward {
    /// The group's [`rigid_pair`] (joints) and their indices among the group's members.
    pair: (usize, usize),
    at: [usize; 2],
    /// The feet below the group (bones, by end joint).
    feet: Vec<usize>,
    /// The body's forward (rest coordinates, unit).
    front: DVec3,
    /// The unit of the costs: the pair's lengths' product, times [`FEET_WEIGHT`].
    unit: f64,
}

impl FeetForward {
    /// For the group of `members` (bones, by end joint) leaving `joint`, with the skeleton's
    /// `feet` and the body's `front`: `None` without a rigid pair among the members or a foot
    /// below the joint.
    pub fn new(
        skel: &Skeleton,
        joint: usize,
        members: &[usize],
        feet: &[usize],
        front: DVec3,
    ) -> Option<FeetForward> {
        let pair = rigid_pair(skel, joint)?;
        let a = members.iter().position(|&c| c == pair.0)?;
        let b = members.iter().position(|&c| c == pair.1)?;
        let feet: Vec<usize> = feet
            .iter()
            .copied()
            .filter(|&t| skel.is_descendant(t, joint))
            .collect();
        let unit = FEET_WEIGHT * skel.bone_length(pair.0) * skel.bone_length(pair.1);
        (!feet.is_empty() && unit > 0.0 && unit.is_finite()).then_some(FeetForward {
            pair,
            at: [a, b],
            feet,
            front,
            unit,
        })
    }

    /// The costs of the group's two readings: `drawn` and `z` its members' drawn vectors and
    /// depths in the first (the second negates the depths), `foot(t)` foot bone t's drawn
    /// vector where it is drawn.
    pub fn costs(
        &self,
        skel: &Skeleton,
        drawn: &[DVec2],
        z: &[f64],
        foot: impl Fn(usize) -> Option<DVec2>,
    ) -> [f64; 2] {
        let mut out = [0.0; 2];
        let [a, b] = self.at;
        for (cost, sign) in out.iter_mut().zip([1.0, -1.0]) {
            let va = DVec3::new(drawn[a].x, drawn[a].y, sign * z[a]);
            let vb = DVec3::new(drawn[b].x, drawn[b].y, sign * z[b]);
            let Some(rot) = frame_rotation(skel, self.pair, va, vb) else {
                continue;
            };
            let forward = rot * self.front;
            for &t in &self.feet {
                let Some(q) = foot(t) else { continue };
                let depth = bone_depth(skel.bone_length(t), q.length()).0;
                let c = reading_cos(q, depth, forward);
                *cost += self.unit * wrong_side_cost(c[0].max(c[1]), FEET_MARGIN);
            }
        }
        out
    }
}

/// Weight of [`FeetForward`]. On the accuracy benchmark's motions with their pelvises made flat
/// (`bench-accuracy --flat-pelvis`; four seeds, 1 px, first-frame bits): without it 88.2 mm,
/// weight 0.3 42.8, 1 and 3 42.4; the motions as captured the same with it as without.
pub const FEET_WEIGHT: f64 = 1.0;

/// How far behind the body's forward a foot may point before [`FeetForward`] costs (the cosine
/// below `-FEET_MARGIN`). Same measure as [`FEET_WEIGHT`]: margin 0.3 43.3 mm, 0 42.4, -0.3 (a
/// foot turned out by more than 72 degrees costs) 43.3.
pub const FEET_MARGIN: f64 = 0.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::registry::load_skeleton;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn a_rigid_group_that_is_not_flat_costs_in_its_mirror_image_only() {
        // A pelvis: a spine up and a little back, two hips aside, down and forward.
        let offsets = [
            DVec3::new(0.0, 1.0, -0.3),
            DVec3::new(0.9, -0.5, 0.4),
            DVec3::new(-0.9, -0.5, 0.4),
        ];
        let h = Handedness::new(&offsets).unwrap();
        for (yaw, pitch) in [(0.0, 0.0), (1.2, 0.3), (2.5, -0.4), (-2.0, 1.0)] {
            let rot = DMat3::from_rotation_x(pitch) * DMat3::from_rotation_y(yaw);
            let v = offsets.map(|o| rot * o);
            let mirror = v.map(|p| DVec3::new(p.x, p.y, -p.z));
            let c = h.costs(v);
            assert!(c[0] < 1e-12 && c[1] > 0.1, "{yaw} {pitch}: {c:?}");
            // The mirror image read as the first reading: the other way round.
            let m = h.costs(mirror);
            assert!(m[1] < 1e-12 && m[0] > 0.1, "{yaw} {pitch}: {m:?}");
        }
        // A flat group (all in one plane) says nothing.
        let flat = [DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        assert_eq!(Handedness::new(&flat), None);
        assert_eq!(Handedness::new(&offsets[..2]), None);
    }

    #[test]
    fn the_human_plugin_declares_its_knees_and_elbows() {
        let skel = load_skeleton("human").unwrap();
        let h = hinges(&skel);
        let names: Vec<&str> = h.iter().map(|h| skel.name(h.joint)).collect();
        for n in ["LeftKnee", "RightKnee", "LeftElbow", "RightElbow"] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
    }

    #[test]
    fn a_knee_folding_forward_costs_and_backward_does_not() {
        let skel = load_skeleton("human").unwrap();
        let h = hinges(&skel);
        let knee = h.iter().find(|h| skel.name(h.joint) == "LeftKnee").unwrap();
        // Standing as in the rest pose: the thigh down, the shin down and back or down and
        // forward.
        let up = DVec3::new(0.0, -0.43, 0.0);
        let back = DVec3::new(0.0, -0.3, -0.2);
        let fwd = DVec3::new(0.0, -0.3, 0.2);
        let rot = DMat3::IDENTITY;
        let side = hinge_side(&skel, knee, rot, up);
        let cost = |l: DVec3| wrong_side_cost(l.normalize().dot(side), 0.0);
        assert!(cost(back) == 0.0 && cost(fwd) > 0.2);
        // The body turned half way round: the sides turn with it.
        let turn = DMat3::from_rotation_y(std::f64::consts::PI);
        let side = hinge_side(&skel, knee, turn, turn * up);
        let cost = |l: DVec3| wrong_side_cost(l.normalize().dot(side), 0.0);
        assert!(cost(turn * back) == 0.0 && cost(back) > 0.2);
        // The shin folding sideways (the side is -z): costs; back and a little aside: free.
        let down = DVec3::NEG_Y;
        let side = hinge_side(&skel, knee, rot, down);
        assert_eq!(knee.wedge, Some(KNEE_WEDGE));
        // Aside (0.5, -1, 0); back and a little aside (0.2, -1, -0.4), the far reading; down.
        let aside = fold_costs(knee, glam::DVec2::new(0.5, -1.0), 0.0, down, side, 1.0, 1.0);
        assert!(aside[0] > 0.1, "{aside:?}");
        let back_aside = fold_costs(knee, glam::DVec2::new(0.2, -1.0), 0.4, down, side, 1.0, 1.0);
        assert_eq!(back_aside[1], 0.0);
        assert_eq!(
            fold_costs(knee, glam::DVec2::NEG_Y, 0.0, down, side, 1.0, 1.0),
            [0.0; 2]
        );
        // Folded 55 degrees off the side (aside 0.82, back 0.57 of the shin's fold): out of
        // the wedge of a thigh hanging as at rest, within it for a thigh swung to a right angle.
        let q = glam::DVec2::new(0.82 * 0.5, -0.866);
        let (hanging, swung) = (
            fold_costs(knee, q, 0.57 * 0.5, down, side, 1.0, 1.0),
            fold_costs(knee, q, 0.57 * 0.5, down, side, 0.0, 1.0),
        );
        assert!(hanging[1] > 0.0 && swung[1] == 0.0, "{hanging:?} {swung:?}");
        // Elbows have no wedge.
        let elbow = h
            .iter()
            .find(|h| skel.name(h.joint) == "LeftElbow")
            .unwrap();
        assert_eq!(elbow.wedge, None);
        // Both costs of a shin's two readings at once: drawn down and aside, read toward the
        // viewer (+z, forward: the wrong side) or away (back, within the wedge).
        let q = glam::DVec2::new(0.1, -0.3);
        let costs = fold_costs(knee, q, 0.2, down, side, 1.0, 1.0);
        assert!(costs[0] > 0.1 && costs[1] == 0.0, "{costs:?}");
        // Drawn far aside: both readings fold out of the knee's wedge, the wrong side's more.
        let q = glam::DVec2::new(0.3, -0.3);
        let costs = fold_costs(knee, q, 0.05, down, side, 1.0, 1.0);
        assert!(costs[1] > 0.0 && costs[0] > costs[1], "{costs:?}");
        // An elbow only pays for the wrong side.
        let e_side = hinge_side(&skel, elbow, rot, down);
        let costs = fold_costs(elbow, q, 0.05, down, e_side, 1.0, 1.0);
        assert!(costs[0] == 0.0 || costs[1] == 0.0, "{costs:?}");
    }

    /// A capture rig's thigh angled in from the hip to the knee above a shin hanging straight
    /// down (a walk of 20 fps held out: 9 degrees): its knee's rest pose folds across the side,
    /// and a leg standing so pays nothing for leaving the wedge, where the same fold of a rig
    /// with a straight rest leg pays.
    #[test]
    fn a_knee_folded_aside_at_rest_stands_so_for_free() {
        let mut skel = load_skeleton("human").unwrap();
        let k = skel.index_of("LeftKnee").unwrap();
        let knee_of = |s: &Skeleton| hinges(s).into_iter().find(|h| h.joint == k).unwrap();
        let straight = knee_of(&skel);
        assert!(straight.rest_across < 1e-6, "{}", straight.rest_across);
        let tilt = DMat3::from_rotation_z(10f64.to_radians());
        skel.joints[k].offset = tilt * skel.joints[k].offset;
        let bent = knee_of(&skel);
        let sin = 10f64.to_radians().sin();
        assert!(
            (bent.rest_across - sin).abs() < 0.02,
            "{}",
            bent.rest_across
        );
        // Standing as at rest: the thigh tilted, the shin drawn down its own line, in the
        // picture plane.
        let thigh = skel.joints[k].offset.normalize();
        let shin = skel.joints[bent.lower].offset;
        let (q, a) = (shin.truncate(), shin.z.abs());
        let costs = |h: &Hinge| {
            let side = hinge_side(&skel, h, DMat3::IDENTITY, thigh);
            fold_costs(h, q, a, thigh, side, 1.0, 1.0)
        };
        assert!(
            costs(&straight).iter().all(|&c| c > 0.0),
            "{:?}",
            costs(&straight)
        );
        assert!(costs(&bent).contains(&0.0), "{:?}", costs(&bent));
    }

    #[test]
    fn an_elbow_folded_back_past_its_limit_costs_and_a_knee_does_not() {
        let skel = load_skeleton("human").unwrap();
        let h = hinges(&skel);
        let find = |n: &str| h.iter().find(|h| skel.name(h.joint) == n).unwrap();
        let (elbow, knee) = (find("LeftElbow"), find("LeftKnee"));
        assert_eq!(elbow.fold_free, Some(ELBOW_FOLD_FREE));
        assert_eq!(knee.fold_free, None);
        // The fold's own part of the costs at prior gain `gain`: the same hinge without the
        // limit subtracted.
        let fold = |hinge: &Hinge, q: glam::DVec2, a: f64, upper: DVec3, gain: f64| {
            let side = hinge_side(&skel, hinge, DMat3::IDENTITY, upper);
            let free = Hinge {
                fold_free: None,
                ..hinge.clone()
            };
            let (with, without) = (
                fold_costs(hinge, q, a, upper, side, 1.0, gain),
                fold_costs(&free, q, a, upper, side, 1.0, gain),
            );
            [with[0] - without[0], with[1] - without[1]]
        };
        // The upper arm pointing at the viewer, a little aside; the forearm drawn on its line:
        // near, the arm is straight (free); far, folded back 157 degrees (costs, at the gain of
        // noisy clicks, and with exact ones at no less than the floor).
        let upper = DVec3::new(0.2, 0.0, 0.98);
        let q = glam::DVec2::new(0.2, 0.0);
        for (gain, weighed) in [(12.0, 12.0), (0.03, FOLD_GAIN_FLOOR)] {
            let c = fold(elbow, q, 0.98, upper, gain);
            let want = weighed * FOLD_WEIGHT * (0.92 - ELBOW_FOLD_FREE).powi(2);
            assert!(c[0] == 0.0 && (c[1] - want).abs() < 0.1 * want, "{c:?}");
        }
        // Folded back 120 degrees: free (cos -0.5).
        let upper = DVec3::new(0.5, 0.0, 0.866);
        let c = fold(elbow, glam::DVec2::new(0.5, 0.0), 0.866, upper, 12.0);
        assert_eq!(c, [0.0; 2]);
        // A knee folds flat in a crouch: nothing.
        let thigh = DVec3::new(0.0, -0.2, 0.98);
        let c = fold(knee, glam::DVec2::new(0.0, -0.2), 0.98, thigh, 12.0);
        assert_eq!(c, [0.0; 2]);
    }

    #[test]
    fn the_feet_say_which_way_a_flat_pelvis_faces_from_the_side_only() {
        let skel = load_skeleton("human").unwrap();
        let hips = skel.index_of("Hips").unwrap();
        let members = skel.rigid_children(hips);
        assert!(Handedness::new(
            &members
                .iter()
                .map(|&c| skel.joints[c].offset)
                .collect::<Vec<_>>()
        )
        .is_none());
        let found = feet(&skel, &hinges(&skel));
        let names: Vec<&str> = found.iter().map(|&t| skel.name(t)).collect();
        assert_eq!(names, ["LeftToe", "RightToe"]);
        let front = trunk_bones(&skel, &hinges(&skel)).unwrap().front;
        let ff = FeetForward::new(&skel, hips, &members, &found, front).unwrap();
        // The costs of the pelvis turned by `turn`, its feet drawn or not.
        let reading = |turn: DMat3, feet_drawn: bool| {
            let v: Vec<DVec3> = members
                .iter()
                .map(|&c| turn * skel.joints[c].offset)
                .collect();
            let drawn: Vec<DVec2> = v.iter().map(|v| v.truncate()).collect();
            let z: Vec<f64> = v.iter().map(|v| v.z).collect();
            let foot = |t: usize| feet_drawn.then(|| (turn * skel.joints[t].offset).truncate());
            ff.costs(&skel, &drawn, &z, foot)
        };
        // Side on (facing +x): the mirror image faces -x, away from where the toes point.
        let side_on = DMat3::from_rotation_y(FRAC_PI_2);
        let side = reading(side_on, true);
        assert!(side[0] == 0.0 && side[1] > 0.01, "{side:?}");
        // From the front the two readings face the camera alike (the pelvis in the plane).
        assert_eq!(reading(DMat3::IDENTITY, true), [0.0, 0.0]);
        // Without the feet drawn, nothing is said.
        assert_eq!(reading(side_on, false), [0.0, 0.0]);
    }

    #[test]
    fn the_turn_of_a_rigid_pair_is_recovered() {
        let skel = load_skeleton("human").unwrap();
        let hips = skel.index_of("Hips").unwrap();
        let pair = rigid_pair(&skel, hips).unwrap();
        let turn = DMat3::from_euler(glam::EulerRot::YXZ, 2.0, -0.4, 0.3);
        let (a, b) = (
            turn * skel.joints[pair.0].offset,
            turn * skel.joints[pair.1].offset,
        );
        let r = frame_rotation(&skel, pair, a, b).unwrap();
        assert!(
            (r - turn).abs().to_cols_array().iter().all(|d| *d < 1e-9),
            "{r:?}"
        );
        // Bones in line give no turn.
        assert!(frame_rotation(&skel, pair, a, a).is_none());
    }

    #[test]
    fn limbs_point_outward_from_the_middle_of_the_body() {
        let human = load_skeleton("human").unwrap();
        let dab = crate::skeleton::bvh::parse(include_str!("../../tests/data/dab.bvh"), "dab.bvh")
            .unwrap()
            .skeleton;
        for skel in [&human, &dab] {
            let rest = skel.rest_positions();
            let h = hinges(skel);
            let (mut legs, mut arms) = (0, 0);
            for h in &h {
                let o = h.outward.unwrap();
                let front = h.front.unwrap();
                assert!(o.dir.dot(front).abs() < 1e-9);
                // Outward: the way the limb's root sits from the middle.
                let p = skel.joints[h.joint].parent.unwrap();
                assert!(o.dir.dot(rest[p] - rest[0]) > 0.0, "{}", skel.name(h.joint));
                assert_eq!(o.in_front_only, h.side.dot(front) > 0.0);
                if o.in_front_only {
                    arms += 1;
                } else {
                    legs += 1;
                }
            }
            assert_eq!((legs, arms), (2, 2));
        }
    }

    #[test]
    fn the_trunk_is_the_spine_neck_and_collars_and_leans_back_little() {
        let dab = crate::skeleton::bvh::parse(include_str!("../../tests/data/dab.bvh"), "dab.bvh")
            .unwrap()
            .skeleton;
        let Trunk { front, lean } = trunk_bones(&dab, &hinges(&dab)).unwrap();
        let flagged: Vec<&str> = (0..dab.len())
            .filter(|&j| lean[j].is_some())
            .map(|j| dab.name(j))
            .collect();
        for n in [
            "Spine1",
            "Spine2",
            "Spine3",
            "Neck",
            "LeftShoulder",
            "RightShoulder",
        ] {
            assert!(flagged.contains(&n), "{n} not in {flagged:?}");
        }
        for n in [
            "Head",
            "LeftArm",
            "LeftForeArm",
            "LeftUpLeg",
            "LeftLeg",
            "Hips",
        ] {
            assert!(!flagged.contains(&n), "{n} in {flagged:?}");
        }
        assert!(front.is_normalized());
        // Leaning forward, upright or a little back: free; far back: costs.
        assert_eq!(trunk_cost(0.8, 0.1), 0.0);
        assert_eq!(trunk_cost(-0.2, 0.1), 0.0);
        assert!(trunk_cost(-0.9, 0.1) > 0.2);
    }

    #[test]
    fn an_arm_crosses_the_body_only_in_front_of_it() {
        let leg = Outward {
            dir: DVec3::X,
            in_front_only: false,
            up: DVec3::Y,
        };
        let arm = Outward {
            dir: DVec3::X,
            in_front_only: true,
            up: DVec3::Y,
        };
        // Straight down, or out to the side: free.
        for o in [leg, arm] {
            assert_eq!(crossing_cost(&o, 0.0, 0.0), 0.0);
            assert_eq!(crossing_cost(&o, 0.9, -0.2), 0.0);
        }
        // Across, 45 degrees: a thigh under the body costs wherever it points, an arm only when
        // it is not in front of the chest.
        let across = -std::f64::consts::FRAC_1_SQRT_2;
        assert!(crossing_cost(&leg, across, 0.7) > 0.0);
        assert!(crossing_cost(&arm, across, 0.0) > 0.0);
        assert_eq!(crossing_cost(&arm, across, 0.7), 0.0);
        assert!(crossing_cost(&arm, across, 0.3) < crossing_cost(&arm, across, 0.0));
    }

    /// A skeleton from (name, parent, offset) rows, as a BVH hierarchy gives it.
    fn tree(rows: &[(&str, Option<&str>, [f64; 3])]) -> Skeleton {
        let rows: Vec<(String, Option<String>, DVec3)> = rows
            .iter()
            .map(|(n, p, o)| (n.to_string(), p.map(str::to_string), DVec3::from_array(*o)))
            .collect();
        Skeleton::from_tree("test", &rows).unwrap()
    }

    /// A motion capture body whose toes are End Sites (not joints) and whose neck and collar
    /// joints all sit at the top of the chest, as in some BVH exports; `bend` tilts the shins
    /// back in the rest pose, `names` says whether the legs are named Left/Right.
    fn footless(bend: f64, names: bool) -> Skeleton {
        let (lh, lk, la) = if names {
            ("LeftHip", "LeftKnee", "LeftAnkle")
        } else {
            ("HipA", "KneeA", "AnkleA")
        };
        let (rh, rk, ra) = if names {
            ("RightHip", "RightKnee", "RightAnkle")
        } else {
            ("HipB", "KneeB", "AnkleB")
        };
        tree(&[
            ("Hips", None, [0.0, 0.0, 0.0]),
            ("Chest", Some("Hips"), [0.0, 10.0, 0.0]),
            ("Chest2", Some("Chest"), [0.0, 16.0, -2.5]),
            ("LeftCollar", Some("Chest2"), [0.0, 17.0, 0.3]),
            ("LeftShoulder", Some("LeftCollar"), [16.0, -3.0, 2.0]),
            ("LeftElbow", Some("LeftShoulder"), [2.6, -25.0, 1.7]),
            ("LeftWrist", Some("LeftElbow"), [2.4, -22.5, 1.0]),
            ("RightCollar", Some("Chest2"), [0.0, 17.0, 0.3]),
            ("RightShoulder", Some("RightCollar"), [-16.0, -3.0, 2.0]),
            ("RightElbow", Some("RightShoulder"), [-2.6, -25.0, 1.7]),
            ("RightWrist", Some("RightElbow"), [-2.4, -22.5, 1.0]),
            ("Neck", Some("Chest2"), [0.0, 17.0, 0.3]),
            ("Head", Some("Neck"), [0.1, 11.4, 4.7]),
            (lh, Some("Hips"), [9.3, 0.0, 3.5]),
            (lk, Some(lh), [-0.5, -48.8, 0.3]),
            (la, Some(lk), [0.2, -38.5, -38.5 * bend]),
            (rh, Some("Hips"), [-10.0, 0.0, 3.1]),
            (rk, Some(rh), [0.3, -48.5, 0.1]),
            (ra, Some(rk), [-1.1, -38.4, -38.4 * bend]),
        ])
    }

    #[test]
    fn legs_without_feet_are_found_and_face_the_way_their_names_say() {
        for bend in [0.0, 0.11] {
            let skel = footless(bend, true);
            let (found, front) = found_hinges(&skel);
            let front = front.expect("a forward direction");
            assert!(front.z > 0.99, "{front:?}");
            let side = |n: &str| found.iter().find(|h| skel.name(h.0) == n).map(|h| h.1);
            for knee in ["LeftKnee", "RightKnee"] {
                assert!(side(knee).is_some_and(|s| s.z < -0.99), "{knee}: {found:?}");
            }
            for elbow in ["LeftElbow", "RightElbow"] {
                assert!(
                    side(elbow).is_some_and(|s| s.z > 0.99),
                    "{elbow}: {found:?}"
                );
            }
            // The chest's collar bones (their "feet" the arms) are not legs.
            assert_eq!(found.len(), 4, "{found:?}");
        }
    }

    #[test]
    fn legs_without_names_face_away_from_the_rest_pose_knee_bend() {
        let (found, front) = found_hinges(&footless(0.11, false));
        assert!(front.is_some_and(|f| f.z > 0.99), "{front:?}");
        assert_eq!(found.len(), 4, "{found:?}");
        // Straight legs with no names and no feet say nothing: no priors rather than wrong ones.
        let (found, front) = found_hinges(&footless(0.0, false));
        assert!(front.is_none() && found.is_empty(), "{front:?} {found:?}");
    }

    #[test]
    fn the_sides_of_joint_names() {
        for n in [
            "LeftUpLeg",
            "left_knee",
            "LKnee",
            "L_Hip",
            "l.knee",
            "Knee_L",
            "mixamorig:LeftLeg",
        ] {
            assert_eq!(named_left(n), Some(true), "{n}");
        }
        for n in ["RightUpLeg", "RKnee", "knee.r", "R_Hip"] {
            assert_eq!(named_left(n), Some(false), "{n}");
        }
        for n in ["Hips", "Leg", "lowerback", "Root", "Neck"] {
            assert_eq!(named_left(n), None, "{n}");
        }
    }

    #[test]
    fn ears_spines_and_tails_are_not_legs() {
        // Pikachu has no knees: its ears are two bones in line, but far from the root.
        let (found, front) = found_hinges(&load_skeleton("pikachu").unwrap());
        assert!(found.is_empty() && front.is_none(), "{found:?} {front:?}");
        // Six arms on a long spine (each segment "in line" with a shoulder "across" it) and
        // footless legs: the legs, named, give forward.
        let six = load_skeleton(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/skeleton_plugins/six_arms.yaml"
        ))
        .unwrap();
        let (_, front) = found_hinges(&six);
        assert!(front.is_some_and(|f| f.z > 0.99), "{front:?}");
    }

    /// The real motion capture skeletons of the benchmark with their toe joints cut off (as in
    /// files whose toes are End Sites) keep the same knees, elbows and forward direction.
    #[test]
    fn real_skeletons_without_their_toes_keep_their_hinges() {
        for name in ["dab", "jumping_jacks", "zombie"] {
            let path = format!("{}/tests/data/{name}.bvh", env!("CARGO_MANIFEST_DIR"));
            let src = std::fs::read_to_string(path).unwrap();
            let skel = crate::skeleton::bvh::parse(&src, name).unwrap().skeleton;
            let toes = |j: usize| skel.name(j).contains("Toe");
            assert!((0..skel.len()).filter(|&j| toes(j)).count() >= 2, "{name}");
            let (cut, _) = skel.without(toes).unwrap();
            let (with, front) = found_hinges(&skel);
            let (without, cut_front) = found_hinges(&cut);
            let (front, cut_front) = (front.unwrap(), cut_front.expect(name));
            assert!(
                front.dot(cut_front) > 0.95,
                "{name}: {front:?} {cut_front:?}"
            );
            let named = |s: &Skeleton, h: &[(usize, DVec3)]| {
                let mut v: Vec<String> = h.iter().map(|x| s.name(x.0).to_string()).collect();
                v.sort();
                v
            };
            assert_eq!(named(&skel, &with), named(&cut, &without), "{name}");
        }
    }

    /// A CMU motion capture skeleton in its T-pose: collar bone, upper arm and forearm in line,
    /// the collar bone (3.66) longer than the forearm (3.36). The elbow is where the upper arm,
    /// the chain's longest bone, ends, not the shoulder (the longer pair of bones there).
    #[test]
    fn a_t_pose_with_long_collar_bones_has_its_elbows_below_the_upper_arm() {
        let mut rows = vec![
            ("hips", None, [0.0, 0.0, 0.0]),
            ("lowerback", Some("hips"), [0.0, 1.0, 0.0]),
            ("thorax", Some("lowerback"), [0.0, 4.0, 0.0]),
            ("neck", Some("thorax"), [0.0, 1.0, 0.0]),
            ("head", Some("neck"), [0.0, 1.0, 0.0]),
        ];
        for (x, [hip, knee, ankle, toes, collar, shoulder, elbow, wrist, hand]) in [
            (
                1.0,
                [
                    "lfemur",
                    "ltibia",
                    "lfoot",
                    "ltoes",
                    "lclavicle",
                    "lhumerus",
                    "lradius",
                    "lwrist",
                    "lhand",
                ],
            ),
            (
                -1.0,
                [
                    "rfemur",
                    "rtibia",
                    "rfoot",
                    "rtoes",
                    "rclavicle",
                    "rhumerus",
                    "rradius",
                    "rwrist",
                    "rhand",
                ],
            ),
        ] {
            rows.extend([
                (hip, Some("hips"), [x, -0.5, 0.0]),
                (knee, Some(hip), [0.0, -4.0, 0.0]),
                (ankle, Some(knee), [0.0, -4.0, 0.0]),
                (toes, Some(ankle), [0.0, -0.5, 1.2]),
                (collar, Some("thorax"), [0.0, 0.0, 0.0]),
                (shoulder, Some(collar), [3.54 * x, 0.9, -0.17]),
                (elbow, Some(shoulder), [4.87 * x, 0.0, 0.0]),
                (wrist, Some(elbow), [3.36 * x, 0.0, 0.0]),
                (hand, Some(wrist), [0.66 * x, 0.0, 0.0]),
            ]);
        }
        let skel = tree(&rows);
        let (found, front) = found_hinges(&skel);
        assert!(front.unwrap().z > 0.9);
        let mut names: Vec<&str> = found.iter().map(|h| skel.name(h.0)).collect();
        names.sort_unstable();
        assert_eq!(names, ["lradius", "ltibia", "rradius", "rtibia"]);
    }

    /// Found in the human plugin's rest pose (as if it declared none): its knees and elbows,
    /// not its neck (two long bones in line across forward too, but up the body).
    #[test]
    fn a_neck_and_head_are_not_an_arm() {
        let skel = load_skeleton("human").unwrap();
        let (found, _) = found_hinges(&skel);
        let mut names: Vec<&str> = found.iter().map(|h| skel.name(h.0)).collect();
        names.sort_unstable();
        assert_eq!(names, ["LeftElbow", "LeftKnee", "RightElbow", "RightKnee"]);
    }
}
