#![no_main]
//! Any text as celcap-keypoints/1, solved on the human skeleton: never a panic, never NaN out.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    let Ok(k) = celcap::formats::keypoints::parse(s) else { return };
    let skel = celcap::skeleton::yaml::parse(include_str!("../../skeleton_plugins/human.yaml")).unwrap();
    let Ok(obs) = k.observations(&skel) else { return };
    if obs.len() > 64 {
        return;
    }
    let times: Vec<f64> = (0..obs.len()).map(|i| i as f64).collect();
    let opts = celcap::solve::SolveOptions { pixels_per_unit: k.pixels_per_unit, ..Default::default() };
    if let Some(sol) = celcap::solve::solve_observations(&skel, &obs, &times, &opts) {
        for p in &sol.solution.poses {
            assert!(p.joints.iter().flatten().all(|j| j.is_finite()));
        }
    }
});
