#![no_main]
//! Any bytes as an OBJ mesh bound to the human skeleton: never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let skel = celcap::skeleton::yaml::parse(include_str!("../../skeleton_plugins/human.yaml")).unwrap();
    let _ = celcap::export::mesh::from_obj_bytes(data, &skel);
});
