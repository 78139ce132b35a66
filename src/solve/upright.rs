//! A standing pose for the priors of a skeleton whose rest pose is not one.
//!
//! The pose priors ([`super::prior`]) read the rest pose: which bones are knees and elbows,
//! which way the body faces, the directions stiff bones keep. Some motion capture files (a
//! Rokoko export, say) give every bone along its own joint's x axis and leave the joints' turns
//! to the motion: with no rotation, every chain lies along one line, legs and arms alike, and no
//! knee or elbow is found. For such a skeleton (no hinge found in its rest pose, none declared)
//! the names say which chains are legs and arms and which side they are on ([`named_left`]):
//! the priors then read the skeleton in a standing pose built from them, legs down, trunk and
//! head up, arms out sideways, feet forward. Each joint's bones turn together (a joint's
//! children keep their offsets relative to each other: a rigid group stays rigid, and the bone
//! lengths stay), so the solve is the same but for its priors. The pose is the priors' only:
//! exports keep the skeleton's own rest pose.

use glam::{DMat3, DQuat, DVec3};

use super::prior::{found_hinges, named_left};
use crate::skeleton::Skeleton;

/// The standing pose's up, left and forward (y up, the figure facing +z, its left at +x).
const UP: DVec3 = DVec3::Y;
const LEFT: DVec3 = DVec3::X;

/// A foot bone's direction in the standing pose: forward and a little down.
fn foot_dir() -> DVec3 {
    DVec3::new(0.0, -0.3, 1.0).normalize()
}

/// The skeleton in a standing pose for its priors, when its own rest pose has no knee or elbow
/// in it, none is declared, and its names show two legs (and arms where there are any) in a
/// way that gives a standing pose with knees. `None` otherwise (the skeleton's own rest pose
/// serves).
pub fn upright(skel: &Skeleton) -> Option<Skeleton> {
    if skel.len() < 3 || skel.joints.iter().any(|j| j.bend.is_some()) {
        return None;
    }
    if !found_hinges(skel).0.is_empty() {
        return None;
    }
    let aims = aims(skel)?;
    let turns = turns(skel, &aims);
    let mut out = skel.clone();
    for j in 1..skel.len() {
        let p = skel.joints[j].parent?;
        out.joints[j].offset = turns[p] * skel.joints[j].offset;
    }
    (!found_hinges(&out).0.is_empty()).then_some(out)
}

/// Words in the names of a leg's joints and of an arm's (lower case), any one in a chain.
const LEG_WORDS: [&str; 9] = [
    "leg", "knee", "thigh", "hip", "foot", "ankle", "shin", "calf", "toe",
];
const ARM_WORDS: [&str; 7] = [
    "arm", "shoulder", "clavicle", "collar", "hand", "elbow", "wrist",
];

/// Whether a name in `j`'s subtree (itself included) has one of `words` in it.
fn named_as(skel: &Skeleton, j: usize, words: &[&str]) -> bool {
    (0..skel.len())
        .filter(|&k| k == j || skel.is_descendant(k, j))
        .any(|k| {
            let n = skel.name(k).to_lowercase();
            words.iter().any(|w| n.contains(w))
        })
}

/// The side (left: true) the names in `j`'s subtree give, the nearest first.
fn side_below(skel: &Skeleton, j: usize) -> Option<bool> {
    let mut queue = std::collections::VecDeque::from([j]);
    while let Some(k) = queue.pop_front() {
        if let Some(s) = named_left(skel.name(k)) {
            return Some(s);
        }
        queue.extend(skel.children(k));
    }
    None
}

/// Every bone's direction in the standing pose, where the names and the tree say it (per joint,
/// the bone ending there): the hips' offsets out to their sides, thighs and shins down, the
/// bones below them forward; the trunk from the root to the chest (the first joint with bones
/// to a left and a right subtree), and the neck and head above it, up; an arm's bones out to
/// its side. `None` without a left and a right leg.
fn aims(skel: &Skeleton) -> Option<Vec<Option<DVec3>>> {
    let mut aim: Vec<Option<DVec3>> = vec![None; skel.len()];
    let side = |left: bool| if left { LEFT } else { -LEFT };
    let members = skel.rigid_children(0);
    // A leg is a chain below the root (nothing branching into two bones) on one side, named as
    // a leg somewhere along it (a tail or a tentacle is not stood on).
    let chain = |c: usize| {
        !(0..skel.len())
            .any(|k| (k == c || skel.is_descendant(k, c)) && skel.rigid_children(k).len() >= 2)
    };
    let legs: Vec<(usize, bool)> = members
        .iter()
        .filter(|&&c| chain(c) && named_as(skel, c, &LEG_WORDS))
        .filter_map(|&c| Some((c, side_below(skel, c)?)))
        .collect();
    if !(legs.iter().any(|l| l.1) && legs.iter().any(|l| !l.1)) {
        return None;
    }
    for &(hip, left) in &legs {
        aim[hip] = Some(side(left));
        let mut j = hip;
        let mut long = 0;
        while let Some(c) = skel.main_child(j) {
            long += 1;
            aim[c] = Some(if long <= 2 { -UP } else { foot_dir() });
            j = c;
        }
    }
    // The trunk: the root's other bone carrying the most joints, up to the chest.
    let Some(spine) = members
        .iter()
        .copied()
        .filter(|c| !legs.iter().any(|l| l.0 == *c))
        .max_by_key(|&c| skel.carried_by(c))
    else {
        return Some(aim);
    };
    let mut j = spine;
    aim[j] = Some(UP);
    loop {
        let kids = skel.rigid_children(j);
        let sides: Vec<Option<bool>> = kids.iter().map(|&c| side_below(skel, c)).collect();
        let chest = sides.contains(&Some(true)) && sides.contains(&Some(false));
        if chest {
            for (&c, s) in kids.iter().zip(&sides) {
                // A side branch not named as an arm (a front leg, a wing) gets no aim.
                let dir = match s {
                    None => UP,
                    Some(left) if named_as(skel, c, &ARM_WORDS) => side(*left),
                    Some(_) => continue,
                };
                for (k, a) in aim.iter_mut().enumerate() {
                    if k == c || skel.is_descendant(k, c) {
                        *a = Some(dir);
                    }
                }
            }
            return Some(aim);
        }
        match skel.main_child(j) {
            Some(c) => {
                aim[c] = Some(UP);
                j = c;
            }
            None => return Some(aim),
        }
    }
}

/// Per joint, the turn of its bones from the rest pose to the standing pose: its parent's, then
/// the turn that takes its bones (as the parent's turn leaves them) to their aims. Two aims
/// apart fix it (the frame of the bone aimed most nearly up and of the one most across it, whose
/// aim only fixes the turn about the first); aims all in one direction fix the shortest turn of
/// their bones' mean direction. A point joint ([`Skeleton::is_point`]) turns with its parent
/// (its bones are its parent's group).
fn turns(skel: &Skeleton, aim: &[Option<DVec3>]) -> Vec<DMat3> {
    let mut turn = vec![DMat3::IDENTITY; skel.len()];
    for j in 0..skel.len() {
        let base = skel.joints[j].parent.map_or(DMat3::IDENTITY, |p| turn[p]);
        if skel.is_point(j) {
            turn[j] = base;
            continue;
        }
        let pairs: Vec<(DVec3, DVec3)> = skel
            .rigid_children(j)
            .into_iter()
            .filter_map(|c| Some(((base * skel.joints[c].offset).normalize(), aim[c]?)))
            .collect();
        // The bone aimed most nearly up leads (a trunk's, a neck's: a collar bone's aim out to
        // the side only says which way the chest faces).
        let Some(&(from, to)) = pairs
            .iter()
            .max_by(|a, b| a.1.dot(UP).total_cmp(&b.1.dot(UP)))
        else {
            turn[j] = base;
            continue;
        };
        // The aim most across the leading one's.
        let across = pairs
            .iter()
            .copied()
            .min_by(|a, b| a.1.dot(to).abs().total_cmp(&b.1.dot(to).abs()))
            .filter(|p| p.1.dot(to).abs() < 0.9 && p.0.cross(from).length() > 1e-6);
        // The root: when the line between its hips needs only turning across (a capture
        // file's pelvis, its lower back leaning back from the hips as a body's does), that turn
        // alone, if it leaves the trunk's bone within 45 degrees of up. Forcing the lower back
        // upright would tilt the pelvis, and with it every stiff bone's direction carried by the
        // pelvis's turn, by that lean (a boxing capture's 25 degrees: its upper body read leaning
        // back).
        if j == 0 {
            if let Some(keep) = hips_across(skel, aim, base) {
                if (keep * from).dot(to) > std::f64::consts::FRAC_1_SQRT_2 {
                    turn[j] = keep * base;
                    continue;
                }
            }
        }
        let fit = match across {
            Some((from2, to2)) => frame(from, from2)
                .zip(frame(to, to2))
                .map(|(f, t)| t * f.transpose()),
            None => None,
        };
        let fit = fit.unwrap_or_else(|| {
            let mean: DVec3 = pairs.iter().map(|p| p.0).sum();
            let mean = mean.normalize_or(from);
            DMat3::from_quat(DQuat::from_rotation_arc(mean, to))
        });
        turn[j] = fit * base;
    }
    turn
}

/// The shortest turn taking the line from the root's right hip to its left one (the root's
/// bones aimed across, [`aims`]; their offsets as `base` leaves them) across the standing pose.
fn hips_across(skel: &Skeleton, aim: &[Option<DVec3>], base: DMat3) -> Option<DMat3> {
    let hip = |dir: DVec3| {
        skel.rigid_children(0)
            .into_iter()
            .find(|&c| aim[c] == Some(dir))
            .map(|c| base * skel.joints[c].offset)
    };
    let line = (hip(LEFT)? - hip(-LEFT)?).try_normalize()?;
    Some(DMat3::from_quat(DQuat::from_rotation_arc(line, LEFT)))
}

/// The right-handed frame of `a` and the part of `b` across it (columns). `None` when they are
/// in line.
fn frame(a: DVec3, b: DVec3) -> Option<DMat3> {
    let e1 = a.normalize();
    let e2 = (b - b.dot(e1) * e1).normalize_or_zero();
    (e2 != DVec3::ZERO).then(|| DMat3::from_cols(e1, e2, e1.cross(e2)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::registry::load_skeleton;

    /// A human skeleton written the way some capture exports write it: every bone along its
    /// joint's own x axis, the joints' turns left to the motion.
    fn along_x() -> Skeleton {
        let j = |n: &str, p: &str, o: [f64; 3]| {
            let parent = (!p.is_empty()).then(|| p.to_string());
            (n.to_string(), parent, DVec3::from(o))
        };
        let joints = vec![
            j("Hips", "", [0.0, 0.0, 0.0]),
            j("Spine", "Hips", [0.0, 13.0, 0.0]),
            j("Spine1", "Spine", [12.7, 0.0, 0.0]),
            j("Spine2", "Spine1", [12.8, 0.0, 0.0]),
            j("Neck", "Spine2", [18.2, 0.0, 0.0]),
            j("Head", "Neck", [11.0, 0.0, 0.0]),
            j("LeftShoulder", "Spine2", [10.4, -7.0, 1.9]),
            j("LeftArm", "LeftShoulder", [13.5, 0.0, 0.0]),
            j("LeftForeArm", "LeftArm", [26.1, 0.0, 0.0]),
            j("LeftHand", "LeftForeArm", [28.9, 0.0, 0.0]),
            j("RightShoulder", "Spine2", [10.4, 7.0, 1.9]),
            j("RightArm", "RightShoulder", [13.5, 0.0, 0.0]),
            j("RightForeArm", "RightArm", [26.1, 0.0, 0.0]),
            j("RightHand", "RightForeArm", [28.9, 0.0, 0.0]),
            j("LeftUpLeg", "Hips", [8.1, 0.0, 0.0]),
            j("LeftLeg", "LeftUpLeg", [43.2, 0.0, 0.0]),
            j("LeftFoot", "LeftLeg", [43.3, 0.0, 0.0]),
            j("LeftToeBase", "LeftFoot", [14.6, 0.0, 0.0]),
            j("RightUpLeg", "Hips", [-8.1, 0.0, 0.0]),
            j("RightLeg", "RightUpLeg", [43.2, 0.0, 0.0]),
            j("RightFoot", "RightLeg", [43.3, 0.0, 0.0]),
            j("RightToeBase", "RightFoot", [14.6, 0.0, 0.0]),
        ];
        Skeleton::from_tree("along_x", &joints).unwrap()
    }

    #[test]
    fn a_skeleton_along_its_joints_axes_stands_up_for_its_priors() {
        let skel = along_x();
        assert!(found_hinges(&skel).0.is_empty());
        let up = upright(&skel).expect("a standing pose");
        let dir = |n: &str| up.joints[up.index_of(n).unwrap()].offset.normalize();
        assert!(dir("LeftLeg").dot(-UP) > 0.99, "{}", dir("LeftLeg"));
        assert!(dir("RightFoot").dot(-UP) > 0.99);
        assert!(dir("LeftToeBase").dot(DVec3::Z) > 0.9);
        assert!(dir("Spine1").dot(UP) > 0.99);
        assert!(dir("Head").dot(UP) > 0.99);
        // The chest turns with its neck up, its collar bones only fixing which way it faces.
        assert!(dir("Neck").dot(UP) > 0.99, "{}", dir("Neck"));
        assert!(dir("LeftForeArm").dot(LEFT) > 0.99);
        assert!(dir("RightHand").dot(-LEFT) > 0.99);
        // Knees and elbows are found in it, knees folding backward.
        let (hinges, front) = found_hinges(&up);
        let names: Vec<&str> = hinges.iter().map(|h| up.name(h.0)).collect();
        for n in ["LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"] {
            assert!(names.contains(&n), "{names:?}");
        }
        assert!(front.unwrap().dot(DVec3::Z) > 0.9);
        // A joint's bones keep their lengths and their angles to each other.
        for j in 1..skel.len() {
            assert!((up.bone_length(j) - skel.bone_length(j)).abs() < 1e-9);
        }
        let chest = skel.index_of("Spine2").unwrap();
        let kids = skel.rigid_children(chest);
        for &a in &kids {
            for &b in &kids {
                let dot = |s: &Skeleton| s.joints[a].offset.dot(s.joints[b].offset);
                assert!((dot(&up) - dot(&skel)).abs() < 1e-9);
            }
        }
    }

    /// A capture file whose pelvis stands as a body's (hips across, below the root, the lower
    /// back leaning back 25 degrees) and whose spine above it lies along its joints' axes: the
    /// pelvis keeps its lean and the spine above it stands up.
    #[test]
    fn a_pelvis_standing_as_a_bodys_keeps_its_lower_backs_lean() {
        let mut skel = along_x();
        let set = |s: &mut Skeleton, n: &str, o: [f64; 3]| {
            let j = s.index_of(n).unwrap();
            s.joints[j].offset = DVec3::from(o);
        };
        set(&mut skel, "Spine", [0.0, 8.48, -3.95]);
        set(&mut skel, "LeftUpLeg", [8.1, -3.0, 0.0]);
        set(&mut skel, "RightUpLeg", [-8.1, -3.0, 0.0]);
        let up = upright(&skel).expect("a standing pose");
        let dir = |n: &str| up.joints[up.index_of(n).unwrap()].offset.normalize();
        let lean = skel.joints[skel.index_of("Spine").unwrap()]
            .offset
            .normalize();
        assert!(dir("Spine").dot(lean) > 0.999, "{}", dir("Spine"));
        assert!(dir("Spine1").dot(UP) > 0.99, "{}", dir("Spine1"));
        assert!(
            dir("LeftUpLeg").dot(
                skel.joints[skel.index_of("LeftUpLeg").unwrap()]
                    .offset
                    .normalize()
            ) > 0.999
        );
        assert!(dir("LeftLeg").dot(-UP) > 0.99);
        // Lying in the file (z up), the pelvis is stood up whole, as before.
        let mut lying = skel.clone();
        for n in ["Spine", "LeftUpLeg", "RightUpLeg"] {
            let j = lying.index_of(n).unwrap();
            let o = lying.joints[j].offset;
            lying.joints[j].offset = DVec3::new(o.x, -o.z, o.y);
        }
        let up = upright(&lying).expect("a standing pose");
        let dir = |n: &str| up.joints[up.index_of(n).unwrap()].offset.normalize();
        assert!(dir("Spine").dot(UP) > 0.99, "{}", dir("Spine"));
    }

    #[test]
    fn chains_not_named_as_legs_are_not_stood_on() {
        let mut skel = along_x();
        for j in 0..skel.len() {
            let n = skel.joints[j]
                .name
                .replace("UpLeg", "Fin1")
                .replace("Leg", "Fin2");
            let n = n.replace("Foot", "Fin3").replace("ToeBase", "Fin4");
            skel.joints[j].name = n;
        }
        assert!(upright(&skel).is_none());
    }

    #[test]
    fn a_skeleton_standing_in_its_rest_pose_is_left_as_it_is() {
        for id in ["human", "cartoon"] {
            let skel = load_skeleton(id).unwrap();
            assert!(upright(&skel).is_none(), "{id}");
        }
    }
}
