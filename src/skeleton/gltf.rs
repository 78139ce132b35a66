//! Skeletons from rigged glTF/GLB files: the first skin's joints and their rest (bind) pose, so a
//! user's existing rig is the skeleton; and that file's skinned mesh for the exports.
//!
//! The gltf crate panics on some malformed files (an animation targeting a node that does not
//! exist, accessors past the end of their buffer): every call into it is guarded, and node
//! indices are checked before use.

use std::path::{Path, PathBuf};

use glam::{DMat4, DVec3, Mat4};

use super::{Skeleton, SkeletonPlugin};
use crate::error::InputError;
use crate::export::mesh::SkinnedMesh;
use crate::guard::guard;

/// Most joints a glTF skeleton may have.
pub const MAX_JOINTS: usize = 4096;

/// A glTF document with its buffers loaded.
pub struct GltfFile {
    doc: gltf::Gltf,
    buffers: Vec<Vec<u8>>,
}

fn decode_base64(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' | b'\n' | b'\r' | b' ' => continue,
            _ => return None,
        } as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

impl GltfFile {
    /// Parses a .gltf or .glb from bytes; external buffers are read from `base` (only plain
    /// relative names inside it).
    pub fn parse(bytes: &[u8], base: Option<&Path>) -> Result<GltfFile, InputError> {
        let owned = bytes.to_vec();
        let doc = match guard(move || gltf::Gltf::from_slice(&owned)) {
            None => {
                return Err(InputError::new(
                    "not a valid glTF file (the glTF reader gave up on it)",
                ))
            }
            Some(Err(e)) => return Err(InputError::new(format!("not a valid glTF file: {e}"))),
            Some(Ok(d)) => d,
        };
        let n_nodes = doc.document.nodes().len();
        for a in doc.document.animations() {
            for c in a.channels() {
                if c.target().node().index() >= n_nodes {
                    return Err(InputError::new(
                        "not a valid glTF file: an animation targets a node that does not exist",
                    ));
                }
            }
        }
        let mut buffers = Vec::new();
        for b in doc.document.buffers() {
            let data = match b.source() {
                gltf::buffer::Source::Bin => doc.blob.clone().ok_or_else(|| {
                    InputError::new("not a valid glTF file: a buffer refers to a missing GLB chunk")
                })?,
                gltf::buffer::Source::Uri(uri) => {
                    if let Some(rest) = uri.strip_prefix("data:") {
                        let payload =
                            rest.split_once(";base64,").map(|x| x.1).ok_or_else(|| {
                                InputError::new("glTF buffer: only base64 data URIs are read")
                            })?;
                        decode_base64(payload)
                            .ok_or_else(|| InputError::new("glTF buffer: bad base64 data URI"))?
                    } else {
                        let rel = PathBuf::from(uri);
                        if rel.is_absolute()
                            || rel
                                .components()
                                .any(|c| !matches!(c, std::path::Component::Normal(_)))
                        {
                            return Err(InputError::new(format!(
                                "glTF buffer '{uri}': only files beside the glTF file are read"
                            )));
                        }
                        let path = base.unwrap_or(Path::new(".")).join(rel);
                        let meta = std::fs::metadata(&path).map_err(|e| {
                            InputError::new(format!("glTF buffer '{}': {e}", path.display()))
                        })?;
                        if meta.len() > crate::export::mesh::MAX_MESH_BYTES {
                            return Err(InputError::new(format!(
                                "glTF buffer '{}' is too large",
                                path.display()
                            )));
                        }
                        std::fs::read(&path).map_err(|e| {
                            InputError::new(format!("glTF buffer '{}': {e}", path.display()))
                        })?
                    }
                }
            };
            if (data.len() as u64) < b.length() as u64 {
                return Err(InputError::new(format!(
                    "not a valid glTF file: buffer {} is shorter than its byteLength",
                    b.index()
                )));
            }
            buffers.push(data);
        }
        Ok(GltfFile { doc, buffers })
    }

    fn parents(&self) -> Vec<Option<usize>> {
        let mut parent = vec![None; self.doc.document.nodes().len()];
        for n in self.doc.document.nodes() {
            for c in n.children() {
                if c.index() < parent.len() {
                    parent[c.index()] = Some(n.index());
                }
            }
        }
        parent
    }

    /// World matrices of every node from the node hierarchy (cycles are cut), each computed
    /// once.
    fn node_worlds(&self) -> Vec<DMat4> {
        let nodes: Vec<gltf::Node> = self.doc.document.nodes().collect();
        let parent = self.parents();
        let mut world: Vec<Option<DMat4>> = vec![None; nodes.len()];
        let mut on_path = vec![false; nodes.len()];
        for i in 0..nodes.len() {
            // Walk up to a node already done (or the top), then come back down.
            let mut chain = Vec::new();
            let mut k = Some(i);
            while let Some(c) = k {
                if world[c].is_some() || on_path[c] {
                    break;
                }
                on_path[c] = true;
                chain.push(c);
                k = parent[c];
            }
            let mut m = k.and_then(|c| world[c]).unwrap_or(DMat4::IDENTITY);
            for &c in chain.iter().rev() {
                let local = Mat4::from_cols_array_2d(&nodes[c].transform().matrix()).as_dmat4();
                m *= local;
                world[c] = Some(m);
            }
        }
        world
            .into_iter()
            .map(|m| m.unwrap_or(DMat4::IDENTITY))
            .collect()
    }

    /// For every node, its index in `joints` when it is one.
    fn joint_of_node(&self, joints: &[usize]) -> std::collections::HashMap<usize, usize> {
        joints.iter().enumerate().map(|(k, &n)| (n, k)).collect()
    }

    /// The first skin's joints (node indices) and each one's rest world position.
    fn skin_rest(&self) -> Result<(gltf::Skin<'_>, Vec<usize>, Vec<DVec3>), InputError> {
        let skin = self
            .doc
            .document
            .skins()
            .next()
            .ok_or_else(|| InputError::new("the glTF file has no skin (no rigged skeleton)"))?;
        let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
        if joints.is_empty() {
            return Err(InputError::new("the glTF skin has no joints"));
        }
        if joints.len() > MAX_JOINTS {
            return Err(InputError::new(format!(
                "the glTF skin has {} joints (at most {MAX_JOINTS} are read)",
                joints.len()
            )));
        }
        let buffers = &self.buffers;
        let skin2 = skin.clone();
        let ibms: Option<Vec<[[f32; 4]; 4]>> = guard(std::panic::AssertUnwindSafe(|| {
            skin2
                .reader(|b| buffers.get(b.index()).map(|v| v.as_slice()))
                .read_inverse_bind_matrices()
                .map(|it| it.collect())
        }))
        .ok_or_else(|| InputError::new("the glTF skin's inverse bind matrices cannot be read"))?;
        let worlds = self.node_worlds();
        let mut pos = Vec::with_capacity(joints.len());
        for (k, &node) in joints.iter().enumerate() {
            let p = match ibms.as_ref().and_then(|m| m.get(k)) {
                Some(m) => {
                    let m = Mat4::from_cols_array_2d(m).as_dmat4();
                    if m.determinant().abs() < 1e-12 || !m.is_finite() {
                        return Err(InputError::new(format!(
                            "glTF skin joint {k}: its inverse bind matrix is not invertible"
                        )));
                    }
                    m.inverse().w_axis.truncate()
                }
                None => worlds[node].w_axis.truncate(),
            };
            if !p.is_finite() {
                return Err(InputError::new(format!(
                    "glTF skin joint {k}: rest position is not a finite number"
                )));
            }
            pos.push(p);
        }
        Ok((skin, joints, pos))
    }

    /// The skeleton of the first skin: each joint's parent is its nearest ancestor node that is a
    /// joint too; offsets are differences of rest positions.
    pub fn skeleton(&self, id: &str) -> Result<Skeleton, InputError> {
        let (_, joints, pos) = self.skin_rest()?;
        let nodes: Vec<gltf::Node> = self.doc.document.nodes().collect();
        let parent = self.parents();
        let names = self.joint_names(&joints, &nodes);
        let index = self.joint_of_node(&joints);
        let mut tree = Vec::with_capacity(joints.len());
        for (k, &node) in joints.iter().enumerate() {
            let mut p = parent[node];
            let mut steps = 0;
            let up = loop {
                match p {
                    None => break None,
                    Some(q) => {
                        if let Some(&kk) = index.get(&q) {
                            break Some(kk);
                        }
                        steps += 1;
                        if steps > nodes.len() {
                            break None;
                        }
                        p = parent[q];
                    }
                }
            };
            let offset = match up {
                Some(u) => pos[k] - pos[u],
                None => DVec3::ZERO,
            };
            tree.push((names[k].clone(), up.map(|u| names[u].clone()), offset));
        }
        let mut skel = Skeleton::from_tree(id, &tree)?;
        skel.description = format!("from the rig (skin) of the glTF file {id}");
        if self.first_skinned_mesh().is_some() {
            skel.mesh = Some(String::new());
        }
        skel.validate()?;
        Ok(skel)
    }

    fn joint_names(&self, joints: &[usize], nodes: &[gltf::Node]) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for (k, &j) in joints.iter().enumerate() {
            let base = nodes[j]
                .name()
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .unwrap_or_else(|| format!("joint{k}"));
            let mut name = base.clone();
            let mut i = 2;
            while seen.contains(&name) {
                name = format!("{base}_{i}");
                i += 1;
            }
            seen.insert(name.clone());
            names.push(name);
        }
        names
    }

    fn first_skinned_mesh(&self) -> Option<gltf::Node<'_>> {
        self.doc
            .document
            .nodes()
            .find(|n| n.mesh().is_some() && n.skin().is_some_and(|s| s.index() == 0))
    }

    /// The first mesh skinned by the first skin, its joints mapped onto `skeleton` by name.
    pub fn skinned_mesh(&self, skeleton: &Skeleton) -> Result<SkinnedMesh, InputError> {
        let (_, joints, _) = self.skin_rest()?;
        let nodes: Vec<gltf::Node> = self.doc.document.nodes().collect();
        let names = self.joint_names(&joints, &nodes);
        let parent = self.parents();
        let index = self.joint_of_node(&joints);
        // Skin joint k -> skeleton joint, by name, else the nearest named ancestor, else root.
        let map: Vec<u16> = (0..joints.len())
            .map(|k| {
                if let Some(i) = skeleton.index_of(&names[k]) {
                    return i as u16;
                }
                let mut p = parent[joints[k]];
                let mut steps = 0;
                while let Some(q) = p {
                    if let Some(&kk) = index.get(&q) {
                        if let Some(i) = skeleton.index_of(&names[kk]) {
                            return i as u16;
                        }
                    }
                    steps += 1;
                    if steps > nodes.len() {
                        break;
                    }
                    p = parent[q];
                }
                0
            })
            .collect();
        let node = self.first_skinned_mesh().ok_or_else(|| {
            InputError::new("the glTF file has no mesh skinned by its first skin")
        })?;
        let mesh = node
            .mesh()
            .ok_or_else(|| InputError::new("the glTF file has no skinned mesh"))?;
        let buffers = &self.buffers;
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
        let mut out = SkinnedMesh {
            name: mesh.name().unwrap_or("mesh").to_string(),
            ..Default::default()
        };
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let read = guard(std::panic::AssertUnwindSafe(|| {
                let r = prim.reader(get);
                let pos: Vec<[f32; 3]> = r.read_positions()?.collect();
                let nrm: Vec<[f32; 3]> = r.read_normals().map(|i| i.collect()).unwrap_or_default();
                let jnt: Vec<[u16; 4]> = r.read_joints(0)?.into_u16().collect();
                let wgt: Vec<[f32; 4]> = r.read_weights(0)?.into_f32().collect();
                let idx: Vec<u32> = match r.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..pos.len() as u32).collect(),
                };
                Some((pos, nrm, jnt, wgt, idx))
            }));
            let Some(Some((pos, nrm, jnt, wgt, idx))) = read else {
                return Err(InputError::new(
                    "the glTF mesh's vertices, joints or weights cannot be read",
                ));
            };
            let nv = pos.len();
            if jnt.len() != nv || wgt.len() != nv {
                return Err(InputError::new(
                    "the glTF mesh's joints and weights do not match its vertices",
                ));
            }
            if out.positions.len() + nv > crate::export::mesh::MAX_VERTICES {
                return Err(InputError::new("the glTF mesh has too many vertices"));
            }
            let base = out.positions.len() as u32;
            for k in 0..nv {
                if pos[k].iter().any(|x| !x.is_finite()) {
                    return Err(InputError::new("a glTF mesh vertex is not a finite number"));
                }
                out.positions.push(pos[k]);
                out.normals.push(nrm.get(k).copied().unwrap_or([0.0; 3]));
                // Merge influences that map to the same skeleton joint.
                let mut jj = [0u16; 4];
                let mut ww = [0f32; 4];
                let mut used = 0;
                for s in 0..4 {
                    let w = wgt[k][s];
                    if !(w > 0.0 && w.is_finite()) {
                        continue;
                    }
                    let sk = *map.get(jnt[k][s] as usize).ok_or_else(|| {
                        InputError::new("a glTF mesh vertex names a joint its skin does not have")
                    })?;
                    if let Some(e) = (0..used).find(|&e| jj[e] == sk) {
                        ww[e] += w;
                    } else {
                        jj[used] = sk;
                        ww[used] = w;
                        used += 1;
                    }
                }
                out.joints.push(jj);
                out.weights.push(ww);
            }
            for i in idx {
                if i as usize >= nv {
                    return Err(InputError::new("a glTF mesh index is out of range"));
                }
                out.indices.push(base + i);
            }
        }
        if out.indices.is_empty() {
            return Err(InputError::new("the glTF mesh has no triangles"));
        }
        Ok(crate::export::mesh::finish_gltf_mesh(out))
    }
}

/// A skeleton plugin backed by a rigged glTF/GLB file.
pub struct GltfPlugin {
    pub id: String,
    pub origin: String,
    pub bytes: Vec<u8>,
    pub base: Option<PathBuf>,
}

impl SkeletonPlugin for GltfPlugin {
    fn id(&self) -> &str {
        &self.id
    }
    fn origin(&self) -> String {
        self.origin.clone()
    }
    fn skeleton(&self) -> Result<Skeleton, InputError> {
        let file = GltfFile::parse(&self.bytes, self.base.as_deref())
            .map_err(|e| e.in_file(&self.origin))?;
        let mut s = file
            .skeleton(&self.id)
            .map_err(|e| e.in_file(&self.origin))?;
        // Its own skinned mesh, when it has one: the file itself.
        if s.mesh.is_some() {
            s.mesh = Path::new(&self.origin)
                .file_name()
                .map(|f| f.to_string_lossy().into_owned());
        }
        Ok(s)
    }
}
