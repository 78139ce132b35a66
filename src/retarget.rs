//! Retargeting a motion onto another skeleton: each target bone takes the world direction of the
//! source bone it is mapped to and keeps its own length. Target joints with no source of their
//! own (a cartoon's nose, ears, head top) ride rigidly on the nearest mapped ancestor's rotation.
//! Pure maths: the demo uses it to draw a cartoon from a real motion capture clip.

use glam::{DMat3, DVec3};

use crate::skeleton::Skeleton;

/// A map from target joints to source joints: `map[target] = Some(source)`.
pub type JointMap = Vec<Option<usize>>;

/// Builds a map from `(target name, source name)` pairs; unknown names are left out.
pub fn joint_map(target: &Skeleton, source: &Skeleton, pairs: &[(&str, &str)]) -> JointMap {
    let mut map = vec![None; target.len()];
    for (t, s) in pairs {
        if let (Some(t), Some(s)) = (target.index_of(t), source.index_of(s)) {
            map[t] = Some(s);
        }
    }
    map
}

/// Target joint positions for one source frame. `src` are the source's world rotations and
/// positions; `rest_fix` rotates the target's rest offsets into the source's rest orientation
/// (identity when both face the same way). Every bone keeps the target's length exactly.
pub fn retarget_frame(
    target: &Skeleton,
    map: &JointMap,
    src: &[(DMat3, DVec3)],
    rest_fix: DMat3,
    scale: f64,
) -> Vec<DVec3> {
    let n = target.len();
    let mut pos = vec![DVec3::ZERO; n];
    // The rotation each target joint's children ride on when they have no source of their own.
    let mut carry = vec![DMat3::IDENTITY; n];
    for j in 0..n {
        match target.joints[j].parent {
            None => {
                let (r, p) = map[j].map_or((DMat3::IDENTITY, DVec3::ZERO), |s| src[s]);
                pos[j] = p * scale;
                carry[j] = r;
            }
            Some(par) => {
                let len = target.bone_length(j);
                let rigid = carry[par] * rest_fix * target.joints[j].offset;
                let dir = match (map[j], map[par]) {
                    (Some(sj), Some(sp)) => {
                        let d = src[sj].1 - src[sp].1;
                        (d.length() > 1e-9).then(|| d.normalize())
                    }
                    _ => None,
                };
                pos[j] = pos[par] + dir.map_or(rigid, |d| d * len);
                carry[j] = map[j].map_or(carry[par], |s| src[s].0);
            }
        }
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::bvh;

    #[test]
    fn a_cartoon_keeps_its_own_bone_lengths_on_a_real_motion() {
        let src = include_str!("../tests/data/jumping_jacks.bvh");
        let data = bvh::parse(src, "jj").unwrap();
        let cartoon =
            crate::skeleton::yaml::parse(include_str!("../skeleton_plugins/cartoon.yaml")).unwrap();
        let map = joint_map(
            &cartoon,
            &data.skeleton,
            &[
                ("Hips", "Hips"),
                ("Chest", "Chest2"),
                ("Neck", "Neck"),
                ("LeftElbow", "LeftElbow"),
            ],
        );
        for f in [0, 40, 80] {
            let p = retarget_frame(
                &cartoon,
                &map,
                &data.world_transforms(f),
                DMat3::IDENTITY,
                1.0,
            );
            for j in cartoon.bones() {
                let par = cartoon.joints[j].parent.unwrap();
                assert!((p[j].distance(p[par]) - cartoon.bone_length(j)).abs() < 1e-9);
            }
        }
    }
}
