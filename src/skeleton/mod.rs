//! The skeleton model: a tree of rigid bones with rest offsets, segments, rigid triples, contact
//! joints and left/right pairs; and the [`SkeletonPlugin`] trait behind which every source of
//! skeletons (YAML files, BVH hierarchies, rigged glTF files) sits.
//!
//! Conventions, stated once: lengths are in the skeleton's own units; rest offsets are in the
//! parent's frame of the rest pose, right-handed, y up, z toward the viewer (the rest pose faces
//! the camera, as BVH and glTF characters usually do). Joint 0 is the root and every joint comes
//! after its parent (topological order), so a forward walk over `joints` visits parents first.

pub mod bvh;
pub mod gltf;
pub mod registry;
pub mod yaml;

use glam::DVec3;

use crate::error::InputError;

pub use registry::{find_plugin, list_plugins, load_skeleton};

/// The longest a bone can be, as a fraction of the skeleton's longest bone, and still be a point
/// ([`Skeleton::is_point`]): 1 %, under 2 px of a 500 px figure's thigh. The shortest other
/// bones of the motion captures in `docs/accuracy.md` are fingers, 5 % of the longest and more.
pub const POINT_BONE: f64 = 0.01;

/// One joint; the bone that ends at it starts at its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent joint; `None` only for the root.
    pub parent: Option<usize>,
    /// Rest offset from the parent (zero for the root). Its length is the bone length.
    pub offset: DVec3,
    /// The segment whose scale the bone ending here uses; `None`: the global scale.
    pub segment: Option<usize>,
    /// Joint-limit prior for the inference of near/far bits: the bone ending at this joint's
    /// *child* bends only toward this side, in the parent's rest frame (e.g. a knee bends
    /// backward: `[0, 0, -1]`). `None`: no prior.
    pub bend: Option<DVec3>,
}

/// A named group of bones sharing one scale (cartoon exaggeration).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub name: String,
    /// The bones, each named by the joint it ends at.
    pub bones: Vec<usize>,
}

/// A skeleton: the topology and rest pose of a character.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Short identifier (`human`, `cartoon`, a file stem).
    pub id: String,
    /// One line describing it.
    pub description: String,
    /// Joints in topological order; joint 0 is the root.
    pub joints: Vec<Joint>,
    pub segments: Vec<Segment>,
    /// Triples of joints on one rigid part (for the three-point scale rule).
    pub rigid_triples: Vec<[usize; 3]>,
    /// Joints that may be planted (feet, hands) for the contact root-depth strategy.
    pub contacts: Vec<usize>,
    /// Left/right pairs.
    pub mirror_pairs: Vec<(usize, usize)>,
    /// The order in which the user clicks joints: root to leaves, every joint once.
    pub click_order: Vec<usize>,
    /// A mesh to drive (OBJ or glTF), relative to the plugin file, when the plugin names one.
    pub mesh: Option<String>,
}

impl Skeleton {
    /// Builds a skeleton from joints in any order, sorting them topologically and validating the
    /// tree. `joints` are `(name, parent name, offset)`; the rest is filled with defaults
    /// (no segments, triples derived from the skeleton, depth-first click order).
    pub fn from_tree(
        id: &str,
        joints: &[(String, Option<String>, DVec3)],
    ) -> Result<Skeleton, InputError> {
        let order = topo_order(joints)?;
        let mut index = std::collections::HashMap::new();
        for (new, &old) in order.iter().enumerate() {
            index.insert(joints[old].0.as_str(), new);
        }
        let out: Vec<Joint> = order
            .iter()
            .map(|&old| {
                let (name, parent, offset) = &joints[old];
                Joint {
                    name: name.clone(),
                    parent: parent.as_ref().map(|p| index[p.as_str()]),
                    offset: if parent.is_some() {
                        *offset
                    } else {
                        DVec3::ZERO
                    },
                    segment: None,
                    bend: None,
                }
            })
            .collect();
        let mut skel = Skeleton {
            id: id.to_string(),
            description: String::new(),
            joints: out,
            segments: Vec::new(),
            rigid_triples: Vec::new(),
            contacts: Vec::new(),
            mirror_pairs: Vec::new(),
            click_order: Vec::new(),
            mesh: None,
        };
        skel.click_order = skel.depth_first_order();
        skel.rigid_triples = skel.derived_rigid_triples();
        Ok(skel)
    }

    pub fn len(&self) -> usize {
        self.joints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Index of the joint with this name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn name(&self, joint: usize) -> &str {
        &self.joints[joint].name
    }

    pub fn parent(&self, joint: usize) -> Option<usize> {
        self.joints[joint].parent
    }

    /// Rest length of the bone ending at `joint` (0 for the root).
    pub fn bone_length(&self, joint: usize) -> f64 {
        self.joints[joint].offset.length()
    }

    /// Children of a joint, in joint order.
    pub fn children(&self, joint: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(joint))
            .map(|(i, _)| i)
    }

    /// Whether the bone ending at `joint` is a point: zero-length, or at most [`POINT_BONE`] of
    /// the skeleton's longest bone (a joint a millimetre from its parent, as some exporters put
    /// the hip and spine joints just off the root: too short to be drawn or to turn anything
    /// that can be seen). The root is not a bone.
    pub fn is_point(&self, joint: usize) -> bool {
        self.joints[joint].parent.is_some() && self.bone_length(joint) <= self.point_length()
    }

    /// The longest a point's bone may be ([`POINT_BONE`] of the longest bone).
    fn point_length(&self) -> f64 {
        POINT_BONE * self.longest_bone()
    }

    /// The rest length of the skeleton's longest bone (0 for a lone root).
    pub fn longest_bone(&self) -> f64 {
        self.bones()
            .map(|j| self.bone_length(j))
            .fold(0.0, f64::max)
    }

    /// The bones leaving a joint that are rigid with each other: its children's bones that are
    /// not points ([`Skeleton::is_point`]), and through a point child (a joint at the same place,
    /// as the hip joints of CMU motion capture) that child's own, whose offsets are then taken as
    /// starting at this joint too.
    pub fn rigid_children(&self, joint: usize) -> Vec<usize> {
        // Every child has a parent: a point is a bone no longer than this.
        let point = self.point_length();
        let mut out = Vec::new();
        let mut stack: Vec<usize> = self.children(joint).collect();
        stack.reverse();
        while let Some(c) = stack.pop() {
            if self.bone_length(c) > point {
                out.push(c);
            } else {
                let mut more: Vec<usize> = self.children(c).collect();
                more.reverse();
                stack.extend(more);
            }
        }
        out
    }

    /// The bone leaving `joint` (through point joints, [`Skeleton::rigid_children`]) that
    /// carries the most joints: the way a chain goes on (from a body's root, its spine).
    pub fn main_child(&self, joint: usize) -> Option<usize> {
        self.rigid_children(joint)
            .into_iter()
            .max_by_key(|&c| self.carried_by(c))
    }

    /// The bones (each named by its end joint): every joint but the root.
    pub fn bones(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.joints.len()).filter(|&j| self.joints[j].parent.is_some())
    }

    /// Rest-pose positions of every joint, root at the origin.
    pub fn rest_positions(&self) -> Vec<DVec3> {
        let mut p = vec![DVec3::ZERO; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(par) = j.parent {
                p[i] = p[par] + j.offset;
            }
        }
        p
    }

    /// Largest distance between two rest joints along the vertical axis and overall: the figure's
    /// span, used to express errors relative to the figure's size.
    pub fn rest_span(&self) -> f64 {
        let p = self.rest_positions();
        let mut span: f64 = 0.0;
        for a in &p {
            for b in &p {
                span = span.max(a.distance(*b));
            }
        }
        span
    }

    /// The skeleton without the joints `cut` names and every joint below them (as a file
    /// where they are End Sites), and for each joint left, its index here. Only the joints and
    /// their rest offsets are kept (no segments, triples, contacts or pairs); an error when
    /// the root would go.
    pub fn without(
        &self,
        cut: impl Fn(usize) -> bool,
    ) -> Result<(Skeleton, Vec<usize>), InputError> {
        let n = self.joints.len();
        let gone = |j: usize| (0..n).any(|t| cut(t) && self.is_descendant(j, t));
        if n == 0 || gone(0) {
            return Err(InputError::new("cutting those joints would cut the root"));
        }
        let rows: Vec<(String, Option<String>, DVec3)> = (0..n)
            .filter(|&j| !gone(j))
            .map(|j| {
                let jt = &self.joints[j];
                let parent = jt.parent.map(|p| self.joints[p].name.clone());
                (jt.name.clone(), parent, jt.offset)
            })
            .collect();
        let out = Skeleton::from_tree(&self.id, &rows)?;
        let old = out
            .joints
            .iter()
            .map(|j| self.index_of(&j.name).unwrap_or(0))
            .collect();
        Ok((out, old))
    }

    /// Whether `joint` is `ancestor` or below it.
    pub fn is_descendant(&self, joint: usize, ancestor: usize) -> bool {
        let mut j = Some(joint);
        while let Some(k) = j {
            if k == ancestor {
                return true;
            }
            j = self.joints[k].parent;
        }
        false
    }

    /// How many joints `joint` carries: itself and every joint below it (what a wrong depth of
    /// the bone ending at it moves).
    pub fn carried_by(&self, joint: usize) -> usize {
        (0..self.joints.len())
            .filter(|&k| self.is_descendant(k, joint))
            .count()
    }

    /// Depth-first order from the root, children in joint order.
    pub fn depth_first_order(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.joints.len());
        let mut stack = vec![0usize];
        while let Some(j) = stack.pop() {
            out.push(j);
            let kids: Vec<usize> = self.children(j).collect();
            for &k in kids.iter().rev() {
                stack.push(k);
            }
        }
        out
    }

    /// Rigid triples found from the skeleton itself: a joint with two or more children has their
    /// rest offsets fixed in its frame, so it is rigid with any two of them. Triples whose rest
    /// triangle is degenerate (collinear points, zero-length bones) give no scale and are left out.
    pub fn derived_rigid_triples(&self) -> Vec<[usize; 3]> {
        self.rigid_triples_through(|_| false)
    }

    /// [`Skeleton::derived_rigid_triples`] with the joints for which `fixed` holds (zero-length
    /// joints that never turn) taken as part of their parent: a joint is rigid with its children
    /// and, through a fixed child, with that child's children.
    pub fn rigid_triples_through(&self, fixed: impl Fn(usize) -> bool) -> Vec<[usize; 3]> {
        let rest = self.rest_positions();
        let mut out = Vec::new();
        for j in 0..self.joints.len() {
            let mut kids = Vec::new();
            for c in self.children(j) {
                if fixed(c) {
                    kids.extend(self.children(c));
                } else {
                    kids.push(c);
                }
            }
            for a in 0..kids.len() {
                for b in a + 1..kids.len() {
                    let t = [j, kids[a], kids[b]];
                    let area = (rest[t[1]] - rest[t[0]])
                        .cross(rest[t[2]] - rest[t[0]])
                        .length();
                    let scale = self.bone_length(kids[a]).max(self.bone_length(kids[b]));
                    if scale > 0.0 && area > 1e-6 * scale * scale {
                        out.push(t);
                    }
                }
            }
        }
        out
    }

    /// The rigid triples to use for the scale: the plugin's own, then those derived from the
    /// skeleton that the plugin did not already name.
    pub fn all_rigid_triples(&self) -> Vec<[usize; 3]> {
        let mut out = self.rigid_triples.clone();
        for t in self.derived_rigid_triples() {
            let mut s = t;
            s.sort();
            if !out.iter().any(|u| {
                let mut v = *u;
                v.sort();
                v == s
            }) {
                out.push(t);
            }
        }
        out
    }

    /// Rest distances between the three points of a triple: (a-b, b-c, c-a).
    pub fn triple_lengths(&self, t: [usize; 3]) -> [f64; 3] {
        let p = self.rest_positions();
        [
            p[t[0]].distance(p[t[1]]),
            p[t[1]].distance(p[t[2]]),
            p[t[2]].distance(p[t[0]]),
        ]
    }

    /// Index of a segment by name.
    pub fn segment_index(&self, name: &str) -> Option<usize> {
        self.segments.iter().position(|s| s.name == name)
    }

    /// Checks the invariants every consumer relies on. Plugins call it; so may anyone who builds
    /// a skeleton by hand.
    pub fn validate(&self) -> Result<(), InputError> {
        if self.joints.is_empty() {
            return Err(InputError::new("the skeleton has no joints"));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, j) in self.joints.iter().enumerate() {
            if j.name.trim().is_empty() {
                return Err(InputError::new(format!("joint {i} has an empty name")));
            }
            if !seen.insert(j.name.as_str()) {
                return Err(InputError::new(format!(
                    "joint '{}': duplicate joint name",
                    j.name
                )));
            }
            match j.parent {
                None if i != 0 => {
                    return Err(InputError::new(format!(
                        "joint '{}': several roots ('{}' and '{}'); a skeleton has one root",
                        j.name, self.joints[0].name, j.name
                    )))
                }
                Some(p) if p >= i => {
                    return Err(InputError::new(format!(
                        "joint '{}': its parent must come before it",
                        j.name
                    )))
                }
                _ => {}
            }
            if !j.offset.is_finite() {
                return Err(InputError::new(format!(
                    "joint '{}': offset is not a finite number",
                    j.name
                )));
            }
            if let Some(s) = j.segment {
                if s >= self.segments.len() {
                    return Err(InputError::new(format!(
                        "joint '{}': unknown segment",
                        j.name
                    )));
                }
            }
        }
        let n = self.joints.len();
        let bad = |what: &str| Err(InputError::new(what.to_string()));
        if self.rigid_triples.iter().flatten().any(|&j| j >= n)
            || self.contacts.iter().any(|&j| j >= n)
            || self.mirror_pairs.iter().any(|&(a, b)| a >= n || b >= n)
        {
            return bad("a triple, contact or mirror pair names a joint out of range");
        }
        let mut order = self.click_order.clone();
        order.sort();
        if order != (0..n).collect::<Vec<_>>() {
            return bad("the click order must name every joint exactly once");
        }
        let mut placed = vec![false; n];
        for &j in &self.click_order {
            if let Some(p) = self.joints[j].parent {
                if !placed[p] {
                    return Err(InputError::new(format!(
                        "click order: '{}' comes before its parent '{}'",
                        self.joints[j].name, self.joints[p].name
                    )));
                }
            }
            placed[j] = true;
        }
        Ok(())
    }
}

/// Topological order of `(name, parent, _)` entries: the index of every entry, parents first,
/// the root first. Finds duplicate names, unknown parents, several roots and cycles.
fn topo_order(joints: &[(String, Option<String>, DVec3)]) -> Result<Vec<usize>, InputError> {
    use std::collections::HashMap;
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (i, (name, _, off)) in joints.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(InputError::new(format!(
                "joint {} has an empty name",
                i + 1
            )));
        }
        if by_name.insert(name.as_str(), i).is_some() {
            return Err(InputError::new(format!(
                "joint '{name}': duplicate joint name"
            )));
        }
        if !off.is_finite() {
            return Err(InputError::new(format!(
                "joint '{name}': offset is not a finite number"
            )));
        }
    }
    let roots: Vec<&str> = joints
        .iter()
        .filter(|j| j.1.is_none())
        .map(|j| j.0.as_str())
        .collect();
    match roots.len() {
        0 if joints.is_empty() => return Err(InputError::new("the skeleton has no joints")),
        0 => {
            return Err(InputError::new(
                "no root joint (every joint has a parent: there is a cycle)",
            ))
        }
        1 => {}
        _ => {
            return Err(InputError::new(format!(
                "joint '{}': several roots ({}); a skeleton has exactly one joint without a parent",
                roots[1],
                roots.join(", ")
            )))
        }
    }
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); joints.len()];
    let mut root = 0;
    for (i, (name, parent, _)) in joints.iter().enumerate() {
        match parent {
            None => root = i,
            Some(p) => {
                let Some(&pi) = by_name.get(p.as_str()) else {
                    return Err(InputError::new(format!(
                        "joint '{name}': unknown parent '{p}'"
                    )));
                };
                if pi == i {
                    return Err(InputError::new(format!(
                        "joint '{name}': is its own parent (a cycle)"
                    )));
                }
                children[pi].push(i);
            }
        }
    }
    // Breadth-first from the root keeps siblings in file order.
    let mut order = vec![root];
    let mut k = 0;
    while k < order.len() {
        let j = order[k];
        order.extend(children[j].iter().copied());
        k += 1;
    }
    if order.len() != joints.len() {
        let reached: std::collections::HashSet<usize> = order.iter().copied().collect();
        let lost = (0..joints.len())
            .find(|i| !reached.contains(i))
            .unwrap_or(0);
        return Err(InputError::new(format!(
            "joint '{}': part of a cycle of parents, not connected to the root '{}'",
            joints[lost].0, joints[root].0
        )));
    }
    // Depth-first order reads better (a limb's joints stay together); rebuild it.
    let mut dfs = Vec::with_capacity(order.len());
    let mut stack = vec![root];
    while let Some(j) = stack.pop() {
        dfs.push(j);
        for &c in children[j].iter().rev() {
            stack.push(c);
        }
    }
    Ok(dfs)
}

/// A source of a skeleton. Implemented by YAML plugin files, BVH files and rigged glTF files; new
/// kinds of source implement it too.
pub trait SkeletonPlugin {
    /// Short identifier used on the command line and in sessions.
    fn id(&self) -> &str;
    /// Where it comes from (`embedded`, a path).
    fn origin(&self) -> String;
    /// Builds and validates the skeleton.
    fn skeleton(&self) -> Result<Skeleton, InputError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(spec: &[(&str, Option<&str>, [f64; 3])]) -> Vec<(String, Option<String>, DVec3)> {
        spec.iter()
            .map(|(n, p, o)| (n.to_string(), p.map(|s| s.to_string()), DVec3::from(*o)))
            .collect()
    }

    #[test]
    fn a_joint_carries_itself_and_every_joint_below_it() {
        let s = Skeleton::from_tree(
            "t",
            &tree(&[
                ("a", None, [0.0; 3]),
                ("b", Some("a"), [0.0, 1.0, 0.0]),
                ("c", Some("b"), [1.0, 0.0, 0.0]),
                ("d", Some("b"), [-1.0, 0.0, 0.0]),
            ]),
        )
        .unwrap();
        let n = |name: &str| s.carried_by(s.index_of(name).unwrap());
        assert_eq!((n("a"), n("b"), n("c"), n("d")), (4, 3, 1, 1));
    }

    #[test]
    fn sorts_parents_first() {
        let s = Skeleton::from_tree(
            "t",
            &tree(&[
                ("b", Some("a"), [0.0, 1.0, 0.0]),
                ("a", None, [0.0; 3]),
                ("c", Some("b"), [1.0, 0.0, 0.0]),
            ]),
        )
        .unwrap();
        assert_eq!(s.joints[0].name, "a");
        assert_eq!(s.parent(2), Some(1));
        s.validate().unwrap();
        assert_eq!(s.bone_length(2), 1.0);
    }

    #[test]
    fn finds_cycles_unknown_parents_and_roots() {
        let e = Skeleton::from_tree(
            "t",
            &tree(&[
                ("a", None, [0.0; 3]),
                ("b", Some("c"), [0.0; 3]),
                ("c", Some("b"), [0.0; 3]),
            ]),
        )
        .unwrap_err();
        assert!(e.message.contains("cycle"), "{e}");
        let e = Skeleton::from_tree(
            "t",
            &tree(&[("a", None, [0.0; 3]), ("b", Some("x"), [0.0; 3])]),
        )
        .unwrap_err();
        assert!(e.message.contains("unknown parent 'x'"), "{e}");
        let e = Skeleton::from_tree("t", &tree(&[("a", None, [0.0; 3]), ("b", None, [0.0; 3])]))
            .unwrap_err();
        assert!(e.message.contains("several roots"), "{e}");
    }

    #[test]
    fn derives_rigid_triples_from_branching_joints() {
        let s = Skeleton::from_tree(
            "t",
            &tree(&[
                ("hips", None, [0.0; 3]),
                ("l", Some("hips"), [0.1, -0.1, 0.0]),
                ("r", Some("hips"), [-0.1, -0.1, 0.0]),
                ("spine", Some("hips"), [0.0, 0.3, 0.0]),
                ("lk", Some("l"), [0.0, -0.4, 0.0]),
            ]),
        )
        .unwrap();
        let t = s.derived_rigid_triples();
        assert_eq!(t.len(), 3);
        assert!(t.iter().all(|t| t[0] == 0));
    }

    #[test]
    fn the_bones_through_a_point_joint_leave_its_parent() {
        // Two legs from joints at the root and a hair off it, a spine from a joint 2 % of the
        // longest bone off it (a bone of its own).
        let s = Skeleton::from_tree(
            "t",
            &tree(&[
                ("hips", None, [0.0; 3]),
                ("l_at", Some("hips"), [0.0; 3]),
                ("r_at", Some("hips"), [0.004, 0.0, 0.0]),
                ("s_at", Some("hips"), [0.0, 0.02, 0.0]),
                ("l", Some("l_at"), [0.1, -1.0, 0.0]),
                ("r", Some("r_at"), [-0.1, -1.0, 0.0]),
                ("spine", Some("s_at"), [0.0, 0.5, 0.0]),
            ]),
        )
        .unwrap();
        let names = |kids: Vec<usize>| -> Vec<&str> { kids.iter().map(|&j| s.name(j)).collect() };
        assert_eq!(names(s.rigid_children(0)), ["l", "r", "s_at"]);
        let point = |name: &str| s.is_point(s.index_of(name).unwrap());
        assert!(point("l_at") && point("r_at") && !point("s_at") && !point("hips"));
        assert_eq!(
            names(s.rigid_children(s.index_of("s_at").unwrap())),
            ["spine"]
        );
    }
}
