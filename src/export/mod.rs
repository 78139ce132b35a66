//! Exports the 3D world can use: BVH, glTF/GLB (skinned, animated, driving the character's own
//! mesh or a generated one) from a solved shot.
//!
//! [`motion`] turns solved joints into joint rotations (maths, no I/O); [`bvh`] and [`gltf`]
//! write them; [`mesh`] reads or makes the mesh the glTF drives.

pub mod bvh;
pub mod gltf;
pub mod mesh;
pub mod motion;

pub use motion::Motion;

use crate::skeleton::Skeleton;

/// What `celcap export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Bvh,
    Gltf,
    Glb,
    Positions,
}

impl Format {
    /// The format an output file's extension names.
    pub fn from_extension(ext: &str) -> Option<Format> {
        match ext.to_ascii_lowercase().as_str() {
            "bvh" => Some(Format::Bvh),
            "gltf" => Some(Format::Gltf),
            "glb" => Some(Format::Glb),
            "json" => Some(Format::Positions),
            _ => None,
        }
    }
}

/// Most joint values (frames x joints, in-betweens included) a BVH export writes, about 1 GB of
/// text: beyond this the shot's times are wrong.
pub const MAX_BVH_VALUES: usize = 30_000_000;

/// The BVH text of a motion sampled at `fps` (in-betweens of key frames included). `None` when
/// the shot's times would need more than [`MAX_BVH_VALUES`] joint values.
pub fn bvh_text(
    skeleton: &Skeleton,
    motion: &Motion,
    fps: f64,
    progress: &mut dyn FnMut(usize),
) -> Option<String> {
    let sampled = motion.resample(fps, MAX_BVH_VALUES / skeleton.len().max(1))?;
    Some(bvh::write_bvh_with_progress(
        skeleton,
        &sampled,
        1.0 / fps,
        progress,
    ))
}
