//! Skeletons (and motion) from BVH files, read with bvh_anim.
//!
//! The skeleton is the BVH hierarchy: every ROOT/JOINT becomes a joint with its OFFSET as the rest
//! offset; End Sites are not joints. A file whose MOTION section is missing or broken still gives
//! its skeleton. bvh_anim panics on some malformed input: every call into it is guarded.

use glam::{DMat3, DVec3};

use super::{Skeleton, SkeletonPlugin};
use crate::error::InputError;
use crate::guard::guard;

/// One rotation or translation channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    PosX,
    PosY,
    PosZ,
    RotX,
    RotY,
    RotZ,
}

/// A BVH file read in full: its skeleton, each joint's channels and the motion.
#[derive(Debug, Clone)]
pub struct BvhData {
    pub skeleton: Skeleton,
    /// Per joint (skeleton order), its channels in file order with their index in a frame row.
    pub channels: Vec<Vec<(Channel, usize)>>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// One row of channel values per frame.
    pub frames: Vec<Vec<f64>>,
    /// Why the motion could not be read, when it could not (the skeleton is still good).
    pub motion_error: Option<String>,
}

fn load_error(e: &bvh_anim::errors::LoadError) -> InputError {
    let line = e.line();
    let mut msg = e.to_string();
    if msg.is_empty() {
        msg = "malformed BVH".into();
    }
    InputError::new(format!("not a valid BVH file: {msg}")).at(line, None)
}

fn parse_raw(src: &str) -> Result<bvh_anim::Bvh, InputError> {
    let owned = src.to_string();
    match guard(move || bvh_anim::from_str(&owned)) {
        None => Err(InputError::new(
            "not a valid BVH file (the BVH reader gave up on it)",
        )),
        Some(Err(e)) => Err(load_error(&e)),
        Some(Ok(b)) => Ok(b),
    }
}

/// The hierarchy part of a BVH text, with an empty motion section, so a file with a broken
/// motion still gives its skeleton.
fn hierarchy_only(src: &str) -> String {
    let head = match src.find("MOTION") {
        Some(i) => &src[..i],
        None => src,
    };
    format!(
        "{}\nMOTION\nFrames: 0\nFrame Time: 0.0333333\n",
        head.trim_end()
    )
}

/// Checks a line of the hierarchy the way bvh_anim reads it, one item per line: it takes the
/// first tokens of a line and drops the rest, so `JOINT Spine { OFFSET 0 1 0` on one line gives
/// a joint with no offset and the braces out of step, a skeleton of zero-length bones.
fn hierarchy_line(line: &str) -> Result<(), String> {
    let toks: Vec<&str> = line.split_whitespace().collect();
    let want = match toks.first().copied() {
        Some("ROOT") | Some("JOINT") => 2,
        Some("End") => 2,
        Some("{") | Some("}") | Some("HIERARCHY") | Some("MOTION") => 1,
        Some("OFFSET") => 4,
        _ => return Ok(()),
    };
    if toks.len() == want {
        Ok(())
    } else {
        let what = match want {
            1 => format!("'{}' must be alone on its line", toks[0]),
            2 => format!("'{}' must have one word after it on its line", toks[0]),
            _ => format!("'{}' must have three numbers after it on its line", toks[0]),
        };
        Err(format!(
            "not a valid BVH file: {what} (a joint's name, each brace and each OFFSET on a line \
             of its own)"
        ))
    }
}

/// `src` with every End Site written so: some exporters name them (`End l_toes_End`), which
/// bvh_anim does not read. Each line keeps its place (and the errors their line numbers).
fn end_sites_named(src: &str) -> std::borrow::Cow<'_, str> {
    let named = |line: &str| {
        let mut toks = line.split_whitespace();
        toks.next() == Some("End") && toks.next().is_some_and(|t| t != "Site")
    };
    if !src.lines().any(named) {
        return std::borrow::Cow::Borrowed(src);
    }
    let mut out = String::with_capacity(src.len());
    for line in src.split_inclusive('\n') {
        let body = line.trim_end_matches(['\r', '\n']);
        if named(body) {
            let indent = &body[..body.len() - body.trim_start().len()];
            out.push_str(indent);
            out.push_str("End Site");
            out.push_str(&line[body.len()..]);
        } else {
            out.push_str(line);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Reads a BVH file from text. `id` names the skeleton (usually the file stem).
pub fn parse(src: &str, id: &str) -> Result<BvhData, InputError> {
    let src = &*end_sites_named(src);
    if !src.trim_start().starts_with("HIERARCHY") {
        return Err(
            InputError::new("not a BVH file: it must start with HIERARCHY").at(Some(1), None),
        );
    }
    if src.matches("HIERARCHY").count() > 1 {
        return Err(InputError::new(
            "not a valid BVH file: HIERARCHY appears twice",
        ));
    }
    // Checks bvh_anim does not make: it sizes buffers from these counts, and an allocation
    // failure aborts the process (no panic to catch).
    let mut frames_declared: Option<(usize, usize)> = None;
    for (i, line) in src.lines().enumerate() {
        if frames_declared.is_none() {
            hierarchy_line(line).map_err(|e| InputError::new(e).at(Some(i + 1), None))?;
        }
        let mut toks = line.split_whitespace();
        match toks.next() {
            Some("CHANNELS") => {
                let declared = toks.next().and_then(|n| n.parse::<usize>().ok());
                let listed = toks.count();
                if declared != Some(listed) || listed > 6 {
                    return Err(InputError::new(format!(
                        "not a valid BVH file: CHANNELS declares {} but lists {listed} (at most 6)",
                        declared.map_or("no count".to_string(), |d| d.to_string())
                    ))
                    .at(Some(i + 1), None));
                }
            }
            Some(t) if t.starts_with("Frames:") && frames_declared.is_none() => {
                let n = t
                    .strip_prefix("Frames:")
                    .filter(|r| !r.is_empty())
                    .or_else(|| toks.next())
                    .and_then(|n| n.parse::<usize>().ok())
                    .unwrap_or(0);
                frames_declared = Some((n, i));
            }
            _ => {}
        }
    }
    let rows = |from: usize| {
        src.lines()
            .skip(from + 1)
            .filter(|l| !l.trim().is_empty())
            .count()
    };
    let motion_too_long = frames_declared.is_some_and(|(n, at)| n > rows(at));
    let (bvh, motion_error) = if motion_too_long {
        let (n, at) = frames_declared.unwrap_or_default();
        let b = parse_raw(&hierarchy_only(src))?;
        (
            b,
            Some(format!(
                "line {}: declares {n} frames but has {} lines of motion",
                at + 1,
                rows(at).saturating_sub(1)
            )),
        )
    } else {
        match parse_raw(src) {
            Ok(b) => (b, None),
            Err(full) => match parse_raw(&hierarchy_only(src)) {
                Ok(b) => (b, Some(full.to_string())),
                Err(_) => return Err(full),
            },
        }
    };
    from_bvh(&bvh, id, motion_error)
}

fn from_bvh(
    bvh: &bvh_anim::Bvh,
    id: &str,
    motion_error: Option<String>,
) -> Result<BvhData, InputError> {
    let mut tree = Vec::new();
    let mut channels_by_file = Vec::new();
    let joints: Vec<_> = bvh.joints().collect();
    if joints.is_empty() {
        return Err(InputError::new("the BVH hierarchy has no joints"));
    }
    let names: Vec<String> = joints.iter().map(|j| j.data().name().to_string()).collect();
    for j in &joints {
        let d = j.data();
        let o = d.offset();
        let parent = d.parent_index().map(|p| names[p].clone());
        tree.push((
            names[d.index()].clone(),
            parent,
            DVec3::new(o.x as f64, o.y as f64, o.z as f64),
        ));
        let ch: Vec<(Channel, usize)> = d
            .channels()
            .iter()
            .map(|c| {
                use bvh_anim::ChannelType as T;
                let k = match c.channel_type() {
                    T::PositionX => Channel::PosX,
                    T::PositionY => Channel::PosY,
                    T::PositionZ => Channel::PosZ,
                    T::RotationX => Channel::RotX,
                    T::RotationY => Channel::RotY,
                    T::RotationZ => Channel::RotZ,
                };
                (k, c.motion_index())
            })
            .collect();
        channels_by_file.push(ch);
    }
    let mut skeleton = Skeleton::from_tree(id, &tree)?;
    skeleton.description = format!("from the BVH hierarchy of {id}");
    // Feet as contacts and Left/Right pairs, found by name.
    for (i, j) in skeleton.joints.iter().enumerate() {
        let n = j.name.to_lowercase();
        let is_leaf = !skeleton.joints.iter().any(|k| k.parent == Some(i));
        if (n.contains("foot") || n.contains("ankle") || n.contains("toe")) && is_leaf {
            skeleton.contacts.push(i);
        }
    }
    for (i, j) in skeleton.joints.iter().enumerate() {
        for (pre, other) in [("Left", "Right"), ("left", "right"), ("L", "R")] {
            if let Some(rest) = j.name.strip_prefix(pre) {
                if let Some(k) = skeleton.index_of(&format!("{other}{rest}")) {
                    skeleton.mirror_pairs.push((i, k));
                    break;
                }
            }
        }
    }
    skeleton.validate()?;
    // Map file order to skeleton order (from_tree may reorder).
    let mut channels = vec![Vec::new(); skeleton.len()];
    for (fi, name) in names.iter().enumerate() {
        let si = skeleton.index_of(name).unwrap_or(fi);
        channels[si] = std::mem::take(&mut channels_by_file[fi]);
    }
    let frames: Vec<Vec<f64>> = if motion_error.is_some() {
        Vec::new()
    } else {
        bvh.frames()
            .map(|f| f.as_slice().iter().map(|&v| v as f64).collect())
            .collect()
    };
    fixed_joint_triples(&mut skeleton, &channels, &frames);
    let frame_time = bvh.frame_time().as_secs_f64();
    Ok(BvhData {
        skeleton,
        channels,
        frame_time: if frame_time > 0.0 && frame_time.is_finite() {
            frame_time
        } else {
            1.0 / 30.0
        },
        frames,
        motion_error,
    })
}

/// The skeleton's rigid triples, with those through the point joints ([`Skeleton::is_point`])
/// the file's own motion never turns ([`Skeleton::rigid_triples_through`]; CMU's hip joints,
/// which have no degree of freedom in the capture's rig: the hips are then rigid with the root,
/// and the pelvis triangle measures the scale of a skeleton that has no other). Only from a
/// motion of two frames or more in which some joint does turn; a point joint that turns (a lower
/// back, a neck) carries nothing rigidly.
fn fixed_joint_triples(
    skeleton: &mut Skeleton,
    channels: &[Vec<(Channel, usize)>],
    frames: &[Vec<f64>],
) {
    let rotations = |j: usize| {
        channels[j]
            .iter()
            .filter(|(c, _)| matches!(c, Channel::RotX | Channel::RotY | Channel::RotZ))
            .map(|&(_, i)| i)
    };
    let still = |i: usize| frames.iter().all(|row| row.get(i) == frames[0].get(i));
    let moves = (0..skeleton.len()).any(|j| rotations(j).any(|i| !still(i)));
    if frames.len() < 2 || !moves {
        return;
    }
    let fixed = |j: usize| {
        skeleton.joints[j].parent.is_some()
            && skeleton.is_point(j)
            && rotations(j).all(still)
            && channels[j]
                .iter()
                .filter(|(c, _)| matches!(c, Channel::PosX | Channel::PosY | Channel::PosZ))
                .all(|&(_, i)| still(i))
    };
    skeleton.rigid_triples = skeleton.rigid_triples_through(fixed);
}

impl BvhData {
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// World positions of every joint in one frame (forward kinematics): local transform =
    /// translate(offset + position channels) * rotations in channel order.
    pub fn world_positions(&self, frame: usize) -> Vec<DVec3> {
        self.world_transforms(frame)
            .into_iter()
            .map(|(_, p)| p)
            .collect()
    }

    /// World rotation and position of every joint in one frame.
    pub fn world_transforms(&self, frame: usize) -> Vec<(DMat3, DVec3)> {
        let row = &self.frames[frame];
        let n = self.skeleton.len();
        let mut rot = vec![DMat3::IDENTITY; n];
        let mut pos = vec![DVec3::ZERO; n];
        for j in 0..n {
            let mut t = self.skeleton.joints[j].offset;
            let mut r = DMat3::IDENTITY;
            for &(c, k) in &self.channels[j] {
                let v = row.get(k).copied().unwrap_or(0.0);
                match c {
                    Channel::PosX => t.x += v,
                    Channel::PosY => t.y += v,
                    Channel::PosZ => t.z += v,
                    Channel::RotX => r *= DMat3::from_rotation_x(v.to_radians()),
                    Channel::RotY => r *= DMat3::from_rotation_y(v.to_radians()),
                    Channel::RotZ => r *= DMat3::from_rotation_z(v.to_radians()),
                }
            }
            match self.skeleton.joints[j].parent {
                None => {
                    rot[j] = r;
                    pos[j] = t;
                }
                Some(p) => {
                    rot[j] = rot[p] * r;
                    pos[j] = pos[p] + rot[p] * t;
                }
            }
        }
        rot.into_iter().zip(pos).collect()
    }
}

/// A skeleton plugin backed by a BVH file's text.
pub struct BvhPlugin {
    pub id: String,
    pub origin: String,
    pub source: String,
}

impl SkeletonPlugin for BvhPlugin {
    fn id(&self) -> &str {
        &self.id
    }
    fn origin(&self) -> String {
        self.origin.clone()
    }
    fn skeleton(&self) -> Result<Skeleton, InputError> {
        parse(&self.source, &self.id)
            .map(|d| d.skeleton)
            .map_err(|e| e.in_file(&self.origin))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TINY: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 1 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Zero
\t\t{
\t\t\tOFFSET 0 0 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 1 0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.04
0 0 0 0 0 0 90 0 0 0 0 0
1 2 3 0 0 0 0 0 0 0 0 0
";

    #[test]
    fn reads_skeleton_and_motion() {
        let d = parse(TINY, "tiny").unwrap();
        assert_eq!(d.skeleton.len(), 3);
        assert_eq!(d.frame_count(), 2);
        assert!((d.frame_time - 0.04).abs() < 1e-6);
        let p = d.world_positions(0);
        // Spine rotated 90 degrees about z: its child offset (0,1,0) -> (-1,0,0)... the child
        // Zero has a zero offset, so it sits on the spine joint.
        assert!((p[1] - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-9);
        let p = d.world_positions(1);
        assert!((p[0] - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-9);
    }

    /// A CMU-style pelvis: the hips hang from zero-length joints below the root, with a spine
    /// from a third one; `motion` the frames' rows (root 6 channels, then 3 per joint).
    fn pelvis(motion: &[&str]) -> Skeleton {
        pelvis_at("0 0 0", motion)
    }

    /// [`pelvis`] with the hip joints at `at` from the root.
    fn pelvis_at(at: &str, motion: &[&str]) -> Skeleton {
        let joint = |name: &str, offset: &str, inner: &str| {
            format!("JOINT {name}\n{{\nOFFSET {offset}\nCHANNELS 3 Zrotation Xrotation Yrotation\n{inner}}}\n")
        };
        let end = "End Site\n{\nOFFSET 0 -1 0\n}\n";
        let leg = |side: &str, x: &str| {
            joint(
                &format!("{side}HipJoint"),
                at,
                &joint(&format!("{side}Hip"), &format!("{x} -0.5 0.2"), end),
            )
        };
        let src = format!(
            "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n{}{}{}}}\nMOTION\nFrames: {}\nFrame Time: 0.04\n{}\n",
            leg("L", "1"),
            leg("R", "-1"),
            joint("lowerback", "0 0 0", &joint("Chest", "0 2 0", end)),
            motion.len(),
            motion.join("\n"),
        );
        parse(&src, "pelvis").unwrap().skeleton
    }

    #[test]
    fn hips_on_joints_the_motion_never_turns_are_a_rigid_triangle() {
        let names = |s: &Skeleton| -> Vec<Vec<String>> {
            s.all_rigid_triples()
                .iter()
                .map(|t| t.iter().map(|&j| s.name(j).to_string()).collect())
                .collect()
        };
        // The lower back turns, the hip joints never do: the hips are rigid with the root, the
        // chest is not.
        let rest = "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0";
        let bent = "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 30 0 0 0";
        assert_eq!(names(&pelvis(&[rest, bent])), [["Hips", "LHip", "RHip"]]);
        // A hip joint that turns carries its hip loosely.
        let hip_turns = "0 0 0 0 0 0 10 0 0 0 0 0 0 0 0 0 0 0 0 0 30 0 0 0";
        assert!(names(&pelvis(&[rest, hip_turns])).is_empty());
        // A motion in which nothing turns says nothing of the rig.
        assert!(names(&pelvis(&[rest, rest])).is_empty());
        assert!(names(&pelvis(&[rest])).is_empty());
        // Hip joints a hair off the root (a thousandth of a bone) are points all the same; half
        // a hip's length off, they are bones.
        let hair = pelvis_at("0.001 0 0", &[rest, bent]);
        assert!(hair.is_point(1));
        assert_eq!(names(&hair), [["Hips", "LHip", "RHip"]]);
        assert!(names(&pelvis_at("0.5 0 0", &[rest, bent])).is_empty());
    }

    /// Some exporters name their End Sites (`End l_toes_End`): read as End Sites, CRLF line
    /// endings and all; an error further down still names its own line.
    #[test]
    fn named_end_sites_are_end_sites() {
        let named = TINY
            .replace("End Site", "End Zero_End")
            .replace('\n', "\r\n");
        let d = parse(&named, "tiny").unwrap();
        let want = parse(TINY, "tiny").unwrap();
        assert_eq!(d.skeleton.len(), want.skeleton.len());
        assert_eq!(d.world_positions(1), want.world_positions(1));
        let bad = named.replace("\t\t\t\tOFFSET 0 1 0", "\t\t\t\tOFFSET 0 1");
        let e = parse(&bad, "tiny").unwrap_err();
        assert!(e.to_string().contains("line 16"), "{e}");
    }

    #[test]
    fn broken_motion_still_gives_the_skeleton() {
        let broken = TINY.replace("1 2 3 0 0 0", "1 2 x 0 0");
        let d = parse(&broken, "tiny").unwrap();
        assert_eq!(d.skeleton.len(), 3);
        assert!(d.motion_error.is_some());
        let none = TINY.split("MOTION").next().unwrap();
        let d = parse(none, "tiny").unwrap();
        assert_eq!(d.skeleton.len(), 3);
    }

    #[test]
    fn hostile_input_is_an_error() {
        assert!(parse("HIERARCHY\nHIERARCHY\n", "x").is_err());
        assert!(parse("HIERARCHY\nROOT\n", "x").is_err());
        assert!(parse("garbage", "x").is_err());
    }
}
