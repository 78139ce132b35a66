//! The mesh an export drives, bound to the skeleton's joints (at most four per vertex), in the
//! skeleton's rest pose and units:
//! - a generated one: a tapered box along every bone, rigid on the bone's start joint;
//! - a character's OBJ (read with tobj), bound to the bones by proximity with smooth weights;
//! - a glTF mesh with its own skin (read with gltf), its joints mapped to the skeleton's by name.

use std::path::Path;

use glam::{DVec3, Vec3};

use crate::error::{Error, InputError, Result};
use crate::guard::guard;
use crate::skeleton::Skeleton;

/// Largest mesh file read (bytes) and vertex count kept.
pub const MAX_MESH_BYTES: u64 = 512 << 20;
pub const MAX_VERTICES: usize = 4_000_000;

/// A triangle mesh with four joint influences per vertex.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkinnedMesh {
    pub name: String,
    pub positions: Vec<[f32; 3]>,
    /// Unit normals, one per vertex.
    pub normals: Vec<[f32; 3]>,
    /// Joint indices (skeleton order); unused slots have weight 0.
    pub joints: Vec<[u16; 4]>,
    /// Weights summing to 1.
    pub weights: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
}

impl SkinnedMesh {
    fn push_vertex(&mut self, p: Vec3, n: Vec3, joints: [u16; 4], weights: [f32; 4]) {
        self.positions.push(p.to_array());
        self.normals.push(n.normalize_or(Vec3::Y).to_array());
        self.joints.push(joints);
        self.weights.push(weights);
    }

    /// Fills missing or bad normals with area-weighted face normals.
    fn fix_normals(&mut self) {
        let bad = self.normals.len() != self.positions.len()
            || self
                .normals
                .iter()
                .any(|n| !(Vec3::from(*n).length() - 1.0).abs().lt(&1e-3));
        if !bad {
            return;
        }
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for t in self.indices.chunks_exact(3) {
            let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
            let (pa, pb, pc) = (
                Vec3::from(self.positions[a]),
                Vec3::from(self.positions[b]),
                Vec3::from(self.positions[c]),
            );
            let n = (pb - pa).cross(pc - pa);
            acc[a] += n;
            acc[b] += n;
            acc[c] += n;
        }
        self.normals = acc
            .into_iter()
            .map(|n| n.normalize_or(Vec3::Y).to_array())
            .collect();
    }
}

/// A tapered box (or a small cube for a one-joint skeleton) per bone, so any viewer shows the
/// motion. Each box hangs rigidly on the bone's start joint.
pub fn generated(skeleton: &Skeleton) -> SkinnedMesh {
    let rest = skeleton.rest_positions();
    let span = skeleton.rest_span().max(1e-6);
    let mut m = SkinnedMesh {
        name: format!("{}-bones", skeleton.id),
        ..Default::default()
    };
    let mut boxes = 0;
    for c in skeleton.bones() {
        let Some(p) = skeleton.parent(c) else {
            continue;
        };
        let (a, b) = (rest[p], rest[c]);
        let len = a.distance(b);
        if len < 1e-6 * span {
            continue;
        }
        let w0 = (0.12 * len).clamp(0.005 * span, 0.04 * span);
        add_box(&mut m, a, b, w0, 0.5 * w0, p as u16);
        boxes += 1;
    }
    if boxes == 0 {
        let a = rest[0];
        let s = 0.05 * span;
        add_box(&mut m, a - DVec3::Y * s, a + DVec3::Y * s, s, s, 0);
    }
    m
}

/// A box from `a` to `b`, half-width `w0` at `a` and `w1` at `b`, flat-shaded (24 vertices).
fn add_box(m: &mut SkinnedMesh, a: DVec3, b: DVec3, w0: f64, w1: f64, joint: u16) {
    let axis = (b - a).normalize();
    let helper = if axis.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::Z
    };
    let u = axis.cross(helper).normalize();
    let v = axis.cross(u);
    let corner = |end: bool, su: f64, sv: f64| -> Vec3 {
        let (c, w) = if end { (b, w1) } else { (a, w0) };
        (c + (u * su + v * sv) * w).as_vec3()
    };
    // Corners: index = end*4 + quadrant, quadrants counter-clockwise seen from b.
    let q = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    let pts: Vec<Vec3> = (0..8)
        .map(|i| corner(i >= 4, q[i % 4].0, q[i % 4].1))
        .collect();
    let faces: [[usize; 4]; 6] = [
        [4, 5, 6, 7], // end cap (faces +axis)
        [3, 2, 1, 0], // start cap
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    for f in faces {
        let base = m.positions.len() as u32;
        let (p0, p1, p2) = (pts[f[0]], pts[f[1]], pts[f[2]]);
        let mut n = (p1 - p0).cross(p2 - p0);
        // Outward: away from the box's centre.
        let centre = ((a + b) * 0.5).as_vec3();
        let fc = (pts[f[0]] + pts[f[1]] + pts[f[2]] + pts[f[3]]) * 0.25;
        let flip = n.dot(fc - centre) < 0.0;
        if flip {
            n = -n;
        }
        for &k in &f {
            m.push_vertex(pts[k], n, [joint, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]);
        }
        if flip {
            m.indices
                .extend_from_slice(&[base, base + 2, base + 1, base, base + 3, base + 2]);
        } else {
            m.indices
                .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Binds points to the skeleton by proximity: for every joint with bones starting at it, the
/// distance to the nearest of those bones; the four nearest joints get weights falling off as
/// 1 / d^4 (smooth across joints), normalised, tiny ones dropped.
pub fn bind_by_proximity(
    skeleton: &Skeleton,
    points: &[[f32; 3]],
) -> (Vec<[u16; 4]>, Vec<[f32; 4]>) {
    let rest = skeleton.rest_positions();
    let span = skeleton.rest_span().max(1e-6);
    // (joint, bone start, bone end)
    let mut bones: Vec<(usize, DVec3, DVec3)> = Vec::new();
    for c in skeleton.bones() {
        if let Some(p) = skeleton.parent(c) {
            bones.push((p, rest[p], rest[c]));
        }
    }
    if bones.is_empty() {
        bones.push((0, rest[0], rest[0]));
    }
    let n = skeleton.len();
    let eps = 1e-3 * span;
    let mut best = vec![f64::INFINITY; n];
    let mut joints = Vec::with_capacity(points.len());
    let mut weights = Vec::with_capacity(points.len());
    for p in points {
        let p = Vec3::from(*p).as_dvec3();
        best.iter_mut().for_each(|d| *d = f64::INFINITY);
        for &(j, a, b) in &bones {
            let d = segment_distance(p, a, b);
            if d < best[j] {
                best[j] = d;
            }
        }
        let mut top: [(f64, usize); 4] = [(f64::INFINITY, 0); 4];
        for (j, &d) in best.iter().enumerate() {
            if d < top[3].0 {
                top[3] = (d, j);
                top.sort_by(|x, y| x.0.total_cmp(&y.0));
            }
        }
        let mut w = [0f64; 4];
        for k in 0..4 {
            if top[k].0.is_finite() {
                let d = top[k].0 + eps;
                w[k] = 1.0 / (d * d * d * d);
            }
        }
        let sum: f64 = w.iter().sum();
        w.iter_mut().for_each(|x| *x /= sum);
        w.iter_mut().for_each(|x| {
            if *x < 0.01 {
                *x = 0.0
            }
        });
        let sum: f64 = w.iter().sum();
        let mut jj = [0u16; 4];
        let mut ww = [0f32; 4];
        let mut used = 0;
        for k in 0..4 {
            if w[k] > 0.0 {
                jj[used] = top[k].1 as u16;
                ww[used] = (w[k] / sum) as f32;
                used += 1;
            }
        }
        normalise_weights(&mut ww);
        joints.push(jj);
        weights.push(ww);
    }
    (joints, weights)
}

/// Makes f32 weights sum to 1 as exactly as f32 allows (the largest takes the remainder).
fn normalise_weights(w: &mut [f32; 4]) {
    let sum: f32 = w.iter().sum();
    if sum.is_nan() || sum <= 0.0 {
        *w = [1.0, 0.0, 0.0, 0.0];
        return;
    }
    w.iter_mut().for_each(|x| *x /= sum);
    let big = (0..4).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
    let rest: f32 = (0..4).filter(|&k| k != big).map(|k| w[k]).sum();
    w[big] = 1.0 - rest;
}

fn check_size(path: &Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.len() > MAX_MESH_BYTES {
        return Err(InputError::new(format!(
            "mesh file too large ({} bytes; at most {} read)",
            meta.len(),
            MAX_MESH_BYTES
        ))
        .in_file(path)
        .into());
    }
    Ok(())
}

/// Reads an OBJ and binds it to the skeleton by proximity.
pub fn from_obj(path: &Path, skeleton: &Skeleton) -> Result<SkinnedMesh> {
    check_size(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_obj_bytes(&bytes, skeleton).map_err(|e| e.in_file(path).into())
}

/// Reads an OBJ from memory (materials are not read).
pub fn from_obj_bytes(bytes: &[u8], skeleton: &Skeleton) -> Result<SkinnedMesh, InputError> {
    let owned = bytes.to_vec();
    let loaded = guard(move || {
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        };
        tobj::load_obj_buf(&mut std::io::Cursor::new(owned), &opts, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
    });
    let models = match loaded {
        None => {
            return Err(InputError::new(
                "not a valid OBJ file (the OBJ reader gave up on it)",
            ))
        }
        Some(Err(e)) => return Err(InputError::new(format!("not a valid OBJ file: {e}"))),
        Some(Ok((models, _))) => models,
    };
    let mut m = SkinnedMesh {
        name: format!("{}-mesh", skeleton.id),
        ..Default::default()
    };
    for model in &models {
        let mesh = &model.mesh;
        let base = m.positions.len();
        let nv = mesh.positions.len() / 3;
        if base + nv > MAX_VERTICES {
            return Err(InputError::new(format!(
                "the mesh has more than {MAX_VERTICES} vertices"
            )));
        }
        for k in 0..nv {
            let p = [
                mesh.positions[3 * k],
                mesh.positions[3 * k + 1],
                mesh.positions[3 * k + 2],
            ];
            if p.iter().any(|x| !x.is_finite()) {
                return Err(InputError::new(format!(
                    "vertex {} of '{}' is not a finite number",
                    k + 1,
                    model.name
                )));
            }
            m.positions.push(p);
            let n = if mesh.normals.len() == mesh.positions.len() {
                [
                    mesh.normals[3 * k],
                    mesh.normals[3 * k + 1],
                    mesh.normals[3 * k + 2],
                ]
            } else {
                [0.0; 3]
            };
            m.normals.push(n);
        }
        for &i in &mesh.indices {
            if i as usize >= nv {
                return Err(InputError::new(format!(
                    "a face of '{}' names vertex {} of {}",
                    model.name,
                    i + 1,
                    nv
                )));
            }
            m.indices.push((base + i as usize) as u32);
        }
    }
    if m.indices.is_empty() {
        return Err(InputError::new("the OBJ file has no faces"));
    }
    m.normals = m
        .normals
        .iter()
        .map(|n| {
            let v = Vec3::from(*n);
            if v.length() > 1e-6 {
                v.normalize().to_array()
            } else {
                [0.0; 3]
            }
        })
        .collect();
    m.fix_normals();
    let (j, w) = bind_by_proximity(skeleton, &m.positions);
    m.joints = j;
    m.weights = w;
    Ok(m)
}

/// Reads the first skinned mesh of a glTF/GLB file and maps its skin's joints onto the skeleton's
/// by name (a joint the skeleton lacks hands its weight to its nearest named ancestor, else the
/// root).
pub fn from_gltf(path: &Path, skeleton: &Skeleton) -> Result<SkinnedMesh> {
    check_size(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let doc = crate::skeleton::gltf::GltfFile::parse(&bytes, path.parent())
        .map_err(|e| e.in_file(path))?;
    doc.skinned_mesh(skeleton)
        .map_err(|e| e.in_file(path).into())
}

pub(crate) fn finish_gltf_mesh(mut m: SkinnedMesh) -> SkinnedMesh {
    for w in &mut m.weights {
        normalise_weights(w);
    }
    m.fix_normals();
    m
}

/// The mesh named by a skeleton (`mesh:` of its plugin, relative to `base`), else the generated
/// one.
pub fn for_skeleton(skeleton: &Skeleton, mesh: Option<&Path>) -> Result<SkinnedMesh> {
    let Some(path) = mesh else {
        return Ok(generated(skeleton));
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "obj" => from_obj(path, skeleton),
        "gltf" | "glb" => from_gltf(path, skeleton),
        _ => Err(InputError::new(format!(
            "unknown mesh file type '.{ext}' (expected .obj, .gltf or .glb)"
        ))
        .in_file(path)
        .into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Skeleton {
        Skeleton::from_tree(
            "chain",
            &[
                ("a".into(), None, DVec3::ZERO),
                ("b".into(), Some("a".into()), DVec3::new(0.0, 1.0, 0.0)),
                ("c".into(), Some("b".into()), DVec3::new(0.0, 1.0, 0.0)),
            ],
        )
        .unwrap()
    }

    #[test]
    fn generated_boxes_are_well_formed() {
        let m = generated(&chain());
        assert_eq!(m.positions.len(), 48);
        assert_eq!(m.indices.len(), 72);
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
        for w in &m.weights {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn proximity_binding_follows_the_bones() {
        let s = chain();
        let (j, w) = bind_by_proximity(&s, &[[0.05, 0.2, 0.0], [0.05, 1.8, 0.0], [0.0, 1.0, 0.0]]);
        // Near the first bone: joint a; near the second: joint b; at the elbow: both.
        assert_eq!(j[0][0], 0);
        assert!(w[0][0] > 0.9);
        assert_eq!(j[1][0], 1);
        assert!(w[1][0] > 0.9);
        assert!(w[2][0] > 0.3 && w[2][1] > 0.3, "{:?}", w[2]);
        for w in &w {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_obj_is_an_error() {
        let s = chain();
        assert!(from_obj_bytes(b"f 1 2 3\n", &s).is_err());
        assert!(from_obj_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", &s).is_err());
        assert!(from_obj_bytes(b"\xff\xfe garbage", &s).is_err());
        let m = from_obj_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &s).unwrap();
        assert_eq!(m.indices.len(), 3);
        assert_eq!(m.weights.len(), 3);
    }
}
