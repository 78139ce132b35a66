#![no_main]
//! Any bytes as a .gltf/.glb rig used as a skeleton (and its skinned mesh): never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(g) = celcap::skeleton::gltf::GltfFile::parse(data, None) {
        if let Ok(s) = g.skeleton("fuzz") {
            let _ = g.skinned_mesh(&s);
        }
    }
});
