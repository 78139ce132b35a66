//! Where skeletons come from: plugins embedded in the binary, YAML files in the user's config
//! directory (`$XDG_CONFIG_HOME/celcap/skeletons/`, else `~/.config/celcap/skeletons/`), and paths
//! (`.yaml`/`.yml`, `.bvh`, `.gltf`/`.glb`). A user file with the id of an embedded plugin wins.

use std::path::{Path, PathBuf};

use super::bvh::BvhPlugin;
use super::gltf::GltfPlugin;
use super::yaml::YamlPlugin;
use super::{Skeleton, SkeletonPlugin};
use crate::error::{Error, InputError};
use crate::formats::read_text;

/// The plugins compiled into the binary: `(id, YAML text)`.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("human", include_str!("../../skeleton_plugins/human.yaml")),
    (
        "cartoon",
        include_str!("../../skeleton_plugins/cartoon.yaml"),
    ),
    (
        "pikachu",
        include_str!("../../skeleton_plugins/pikachu.yaml"),
    ),
];

/// The user's plugin directory, when a home or config directory is known.
pub fn user_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("CELCAP_SKELETON_DIR") {
        return Some(PathBuf::from(d));
    }
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("celcap").join("skeletons"))
}

/// Every plugin that can be named by id: the user's files, then the embedded ones they do not
/// shadow.
pub fn list_plugins() -> Vec<Box<dyn SkeletonPlugin>> {
    let mut out: Vec<Box<dyn SkeletonPlugin>> = Vec::new();
    if let Some(dir) = user_dir() {
        if let Ok(rd) = std::fs::read_dir(&dir) {
            let mut paths: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
            paths.sort();
            for p in paths {
                if matches!(
                    extension(&p).as_str(),
                    "yaml" | "yml" | "bvh" | "gltf" | "glb"
                ) {
                    if let Ok(plugin) = plugin_from_path(&p) {
                        out.push(plugin);
                    }
                }
            }
        }
    }
    for (id, src) in EMBEDDED {
        if !out.iter().any(|p| p.id() == *id) {
            out.push(Box::new(YamlPlugin {
                id: id.to_string(),
                origin: format!("<embedded {id}>"),
                source: src.to_string(),
            }));
        }
    }
    out
}

fn extension(p: &Path) -> String {
    p.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("skeleton")
        .to_string()
}

/// A plugin backed by the file at `path`, chosen by its extension.
pub fn plugin_from_path(path: &Path) -> Result<Box<dyn SkeletonPlugin>, Error> {
    let origin = path.display().to_string();
    match extension(path).as_str() {
        "yaml" | "yml" => {
            let source = read_text(path)?;
            // The id is the file's own, so `celcap skeleton list` shows what sessions name.
            let id = serde_yaml::from_str::<serde_yaml::Value>(&source)
                .ok()
                .and_then(|v| v.get("id").and_then(|i| i.as_str()).map(str::to_string))
                .unwrap_or_else(|| stem(path));
            Ok(Box::new(YamlPlugin { id, origin, source }))
        }
        "bvh" => Ok(Box::new(BvhPlugin {
            id: stem(path),
            origin,
            source: read_text(path)?,
        })),
        "gltf" | "glb" => {
            let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
            if meta.len() > crate::export::mesh::MAX_MESH_BYTES {
                return Err(InputError::new("glTF file too large").in_file(path).into());
            }
            Ok(Box::new(GltfPlugin {
                id: stem(path),
                origin,
                bytes: std::fs::read(path).map_err(|e| Error::io(path, e))?,
                base: path.parent().map(Path::to_path_buf),
            }))
        }
        ext => Err(InputError::new(format!(
            "unknown skeleton file type '.{ext}' (expected .yaml, .yml, .bvh, .gltf or .glb)"
        ))
        .in_file(path)
        .into()),
    }
}

/// Finds a plugin by id or path. A spec that names an existing file, or looks like a file name,
/// is a path; anything else is an id.
pub fn find_plugin(spec: &str) -> Result<Box<dyn SkeletonPlugin>, Error> {
    let path = Path::new(spec);
    let looks_like_file = spec.contains('/')
        || spec.contains('\\')
        || matches!(
            extension(path).as_str(),
            "yaml" | "yml" | "bvh" | "gltf" | "glb"
        );
    if path.is_file() || looks_like_file {
        return plugin_from_path(path);
    }
    let mut all = list_plugins();
    if let Some(i) = all.iter().position(|p| p.id() == spec) {
        return Ok(all.swap_remove(i));
    }
    let ids: Vec<String> = all.iter().map(|p| p.id().to_string()).collect();
    Err(InputError::new(format!(
        "unknown skeleton '{spec}' (known: {}; or give a .yaml, .bvh, .gltf or .glb file)",
        ids.join(", ")
    ))
    .into())
}

/// Loads and validates a skeleton by id or path.
pub fn load_skeleton(spec: &str) -> Result<Skeleton, Error> {
    Ok(find_plugin(spec)?.skeleton()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_plugin_loads_and_validates() {
        for (id, src) in EMBEDDED {
            let s = super::super::yaml::parse(src).unwrap_or_else(|e| panic!("{id}: {e}"));
            assert_eq!(&s.id, id);
            s.validate().unwrap();
            assert!(!s.segments.is_empty(), "{id} has segments");
            assert!(!s.all_rigid_triples().is_empty(), "{id} has rigid triples");
            assert!(!s.contacts.is_empty(), "{id} has contacts");
        }
    }

    #[test]
    fn unknown_id_lists_the_known_ones() {
        let e = find_plugin("no-such-skeleton").err().unwrap();
        assert!(e.to_string().contains("human"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }
}
