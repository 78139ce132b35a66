//! glTF 2.0 (.gltf + .bin, or .glb) from a skeleton, a motion and a skinned mesh, built with
//! gltf-json.
//!
//! - One node per joint (name, rest offset as translation, children); the skin lists them all with
//!   inverse bind matrices of the rest pose (rest rotations are the identity, so each is a
//!   translation by minus the joint's rest position).
//! - A mesh node at the scene's root with the mesh and the skin (no transform of its own, as the
//!   spec asks of skinned meshes).
//! - One animation: a rotation channel per joint and the root's translation, LINEAR, at the
//!   motion's own sample times (shifted so that the first is 0).

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::mesh::SkinnedMesh;
use super::motion::Motion;
use crate::skeleton::Skeleton;

/// Binary buffer being filled, with its views.
struct Bin {
    bytes: Vec<u8>,
}

impl Bin {
    fn align(&mut self) {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
    }
}

fn f32s(bin: &mut Vec<u8>, v: &[f32]) {
    bin.reserve(v.len() * 4);
    for x in v {
        bin.extend_from_slice(&x.to_le_bytes());
    }
}

/// How the buffer is referred to: a file name next to the .gltf, or the GLB's own chunk.
pub enum BufferUri<'a> {
    File(&'a str),
    Glb,
}

struct Builder {
    root: json::Root,
    bin: Bin,
    buffer: json::Index<json::Buffer>,
}

impl Builder {
    fn view(
        &mut self,
        bytes: impl FnOnce(&mut Vec<u8>),
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        self.bin.align();
        let start = self.bin.bytes.len();
        bytes(&mut self.bin.bytes);
        let len = self.bin.bytes.len() - start;
        self.root.push(json::buffer::View {
            buffer: self.buffer,
            byte_length: USize64::from(len),
            byte_offset: Some(USize64::from(start)),
            byte_stride: None,
            extensions: None,
            extras: Default::default(),
            name: None,
            target: target.map(Valid),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        count: usize,
        ct: json::accessor::ComponentType,
        ty: json::accessor::Type,
        min: Option<Vec<f32>>,
        max: Option<Vec<f32>>,
        name: Option<String>,
    ) -> json::Index<json::Accessor> {
        let value = |v: Vec<f32>| json::Value::from(v);
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: Some(USize64(0)),
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(ct)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(ty),
            min: min.map(value),
            max: max.map(value),
            name,
            normalized: false,
            sparse: None,
        })
    }
}

fn min_max3(points: &[[f32; 3]]) -> (Vec<f32>, Vec<f32>) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo.to_vec(), hi.to_vec())
}

fn quat32(q: DQuat) -> [f32; 4] {
    let v = [q.x as f32, q.y as f32, q.z as f32, q.w as f32];
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 && n.is_finite() {
        [v[0] / n, v[1] / n, v[2] / n, v[3] / n]
    } else {
        [0.0, 0.0, 0.0, 1.0]
    }
}

fn vec32(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Largest magnitude written into a glTF's 32-bit floats (f32::MAX is about 3.4e38; the margin
/// keeps the key times' nudges apart and the inverse bind matrices finite).
pub const MAX_F32_VALUE: f64 = 1e38;

/// Checks that every number the glTF of this skeleton, motion and mesh holds fits glTF's 32-bit
/// floats: rest offsets and positions, the mesh, the root's path and the key times. `Err` says
/// what does not (a shot solved at an absurd scale puts its root beyond 1e38 units).
pub fn check_f32_range(
    skeleton: &Skeleton,
    motion: &Motion,
    mesh: &SkinnedMesh,
) -> Result<(), String> {
    let fits = |v: DVec3| v.is_finite() && v.abs().max_element() <= MAX_F32_VALUE;
    let too_big = |what: &str| {
        Err(format!(
            "{what} beyond what glTF's 32-bit floats hold (magnitude {MAX_F32_VALUE:e}): export BVH or positions, or check the scale (pixels per unit)"
        ))
    };
    let rest = skeleton.rest_positions();
    if !skeleton.joints.iter().all(|j| fits(j.offset)) || !rest.iter().all(|&p| fits(p)) {
        return too_big("the skeleton's rest pose reaches");
    }
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !mesh.positions.iter().all(|p| finite(p))
        || !mesh.normals.iter().all(|p| finite(p))
        || !mesh.weights.iter().all(|p| finite(p))
    {
        return Err("the mesh holds a number that is not finite".into());
    }
    if !motion.root.iter().all(|&r| fits(r)) {
        return too_big("the root's path reaches");
    }
    if let Some(&t0) = motion.times.first() {
        if !motion
            .times
            .iter()
            .all(|&t| fits(DVec3::new(t - t0, 0.0, 0.0)))
        {
            return too_big("the key times span");
        }
    }
    Ok(())
}

/// [`build`] after [`check_f32_range`]: what `celcap export` writes.
pub fn try_build(
    skeleton: &Skeleton,
    motion: &Motion,
    mesh: &SkinnedMesh,
    uri: BufferUri,
    progress: &mut dyn FnMut(usize),
) -> Result<(json::Root, Vec<u8>), String> {
    check_f32_range(skeleton, motion, mesh)?;
    Ok(build(skeleton, motion, mesh, uri, progress))
}

/// The glTF document and its binary buffer. `progress(k)` is called as joints' tracks are written.
/// Every value must fit an f32 ([`check_f32_range`]; [`try_build`] checks first).
pub fn build(
    skeleton: &Skeleton,
    motion: &Motion,
    mesh: &SkinnedMesh,
    uri: BufferUri,
    progress: &mut dyn FnMut(usize),
) -> (json::Root, Vec<u8>) {
    let n = skeleton.len();
    let mut b = Builder {
        root: json::Root::default(),
        bin: Bin { bytes: Vec::new() },
        buffer: json::Index::new(0),
    };
    b.root.asset = json::Asset {
        generator: Some(format!("celcap {}", env!("CARGO_PKG_VERSION"))),
        version: "2.0".into(),
        ..Default::default()
    };
    // The buffer is pushed first (index 0); its length is set at the end.
    b.buffer = b.root.push(json::Buffer {
        byte_length: USize64(0),
        extensions: None,
        extras: Default::default(),
        name: None,
        uri: match uri {
            BufferUri::File(f) => Some(f.to_string()),
            BufferUri::Glb => None,
        },
    });

    // Joint nodes, in skeleton order (node index = joint index).
    let rest = skeleton.rest_positions();
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let kids: Vec<json::Index<json::Node>> = skeleton
            .children(j)
            .map(|c| json::Index::new(c as u32))
            .collect();
        // The root's rest position is the origin; the animation moves it.
        let translation = if joint.parent.is_some() {
            joint.offset
        } else {
            DVec3::ZERO
        };
        b.root.push(json::Node {
            children: (!kids.is_empty()).then_some(kids),
            name: Some(joint.name.clone()),
            translation: (translation != DVec3::ZERO).then(|| vec32(translation)),
            ..Default::default()
        });
    }

    // Inverse bind matrices: translate(-rest position), column-major.
    let ibm_view = b.view(
        |bin| {
            for p in &rest {
                let m = glam::Mat4::from_translation(-glam::Vec3::new(
                    p.x as f32, p.y as f32, p.z as f32,
                ));
                f32s(bin, &m.to_cols_array());
            }
        },
        None,
    );
    let ibm = b.accessor(
        ibm_view,
        n,
        json::accessor::ComponentType::F32,
        json::accessor::Type::Mat4,
        None,
        None,
        None,
    );
    let skin = b.root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints: (0..n).map(|j| json::Index::new(j as u32)).collect(),
        name: Some(skeleton.id.clone()),
        skeleton: Some(json::Index::new(0)),
    });

    // The mesh.
    use json::accessor::{ComponentType as C, Type as T};
    use json::buffer::Target;
    let vcount = mesh.positions.len();
    let pos_view = b.view(
        |bin| f32s(bin, bytemuck_flat3(&mesh.positions)),
        Some(Target::ArrayBuffer),
    );
    let (lo, hi) = min_max3(&mesh.positions);
    let pos = b.accessor(pos_view, vcount, C::F32, T::Vec3, Some(lo), Some(hi), None);
    let nrm_view = b.view(
        |bin| f32s(bin, bytemuck_flat3(&mesh.normals)),
        Some(Target::ArrayBuffer),
    );
    let nrm = b.accessor(nrm_view, vcount, C::F32, T::Vec3, None, None, None);
    let jnt_view = b.view(
        |bin| {
            for j in &mesh.joints {
                for x in j {
                    bin.extend_from_slice(&x.to_le_bytes());
                }
            }
        },
        Some(Target::ArrayBuffer),
    );
    let jnt = b.accessor(jnt_view, vcount, C::U16, T::Vec4, None, None, None);
    let wgt_view = b.view(
        |bin| {
            for w in &mesh.weights {
                f32s(bin, w);
            }
        },
        Some(Target::ArrayBuffer),
    );
    let wgt = b.accessor(wgt_view, vcount, C::F32, T::Vec4, None, None, None);
    let idx_view = b.view(
        |bin| {
            for i in &mesh.indices {
                bin.extend_from_slice(&i.to_le_bytes());
            }
        },
        Some(Target::ElementArrayBuffer),
    );
    let idx = b.accessor(
        idx_view,
        mesh.indices.len(),
        C::U32,
        T::Scalar,
        None,
        None,
        None,
    );
    let mut attributes = BTreeMap::new();
    use json::mesh::Semantic;
    attributes.insert(Valid(Semantic::Positions), pos);
    attributes.insert(Valid(Semantic::Normals), nrm);
    attributes.insert(Valid(Semantic::Joints(0)), jnt);
    attributes.insert(Valid(Semantic::Weights(0)), wgt);
    let mesh_index = b.root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(mesh.name.clone()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(idx),
            material: None,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });
    let mesh_node = b.root.push(json::Node {
        mesh: Some(mesh_index),
        skin: Some(skin),
        name: Some(mesh.name.clone()),
        ..Default::default()
    });

    // The animation.
    let frames = motion.frames();
    if frames > 0 {
        let t0 = motion.times[0];
        let times: Vec<f32> = motion.times.iter().map(|t| (t - t0) as f32).collect();
        // f32 rounding could make two close times equal: keep them strictly increasing.
        let mut times_fixed = times.clone();
        for k in 1..times_fixed.len() {
            if times_fixed[k] <= times_fixed[k - 1] {
                times_fixed[k] = f32::from_bits(times_fixed[k - 1].to_bits() + 1);
            }
        }
        let tmin = times_fixed[0];
        let tmax = times_fixed[frames - 1];
        let tview = b.view(|bin| f32s(bin, &times_fixed), None);
        let input = b.accessor(
            tview,
            frames,
            C::F32,
            T::Scalar,
            Some(vec![tmin]),
            Some(vec![tmax]),
            None,
        );
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut push_track = |b: &mut Builder,
                              output: json::Index<json::Accessor>,
                              node: usize,
                              path: json::animation::Property| {
            let sampler = json::Index::new(samplers.len() as u32);
            samplers.push(json::animation::Sampler {
                extensions: None,
                extras: Default::default(),
                input,
                interpolation: Valid(json::animation::Interpolation::Linear),
                output,
            });
            channels.push(json::animation::Channel {
                sampler,
                target: json::animation::Target {
                    extensions: None,
                    extras: Default::default(),
                    node: json::Index::new(node as u32),
                    path: Valid(path),
                },
                extensions: None,
                extras: Default::default(),
            });
            let _ = b;
        };
        let rview = b.view(
            |bin| {
                for r in &motion.root {
                    f32s(bin, &vec32(*r));
                }
            },
            None,
        );
        let racc = b.accessor(rview, frames, C::F32, T::Vec3, None, None, None);
        push_track(&mut b, racc, 0, json::animation::Property::Translation);
        for j in 0..n {
            let view = b.view(
                |bin| {
                    bin.reserve(frames * 16);
                    for f in 0..frames {
                        f32s(bin, &quat32(motion.local[f * n + j]));
                    }
                },
                None,
            );
            let acc = b.accessor(view, frames, C::F32, T::Vec4, None, None, None);
            push_track(&mut b, acc, j, json::animation::Property::Rotation);
            progress(j + 1);
        }
        b.root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels,
            name: Some("celcap".into()),
            samplers,
        });
    }

    let scene = b.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some(skeleton.id.clone()),
        nodes: vec![json::Index::new(0), mesh_node],
    });
    b.root.scene = Some(scene);
    b.bin.align();
    let len = b.bin.bytes.len();
    b.root.buffers[0].byte_length = USize64::from(len);
    (b.root, b.bin.bytes)
}

fn bytemuck_flat3(v: &[[f32; 3]]) -> &[f32] {
    // [[f32; 3]] is laid out as consecutive f32s.
    v.as_flattened()
}

/// A .glb file's bytes.
pub fn to_glb(root: &json::Root, bin: Vec<u8>) -> Result<Vec<u8>, String> {
    let json = json::serialize::to_vec(root).map_err(|e| e.to_string())?;
    if json.len() as u64 + bin.len() as u64 + 64 > u32::MAX as u64 {
        return Err("the motion is too long for a GLB file (over 4 GiB): export .gltf".into());
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: std::borrow::Cow::Owned(json),
        bin: Some(std::borrow::Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| e.to_string())
}

/// A .gltf file's text.
pub fn to_gltf_text(root: &json::Root) -> Result<String, String> {
    json::serialize::to_string_pretty(root).map_err(|e| e.to_string())
}
