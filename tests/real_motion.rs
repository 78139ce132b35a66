//! End to end on real motion capture: BVH -> orthographic clicks with exact bits -> solve -> the
//! same 3D joints (root-relative) within 0.1 mm on a figure scaled to 1.7 m.

use celcap::skeleton::bvh;
use celcap::solve::{solve_observations, OrbitCamera, SolveOptions};
use celcap::synth::{observe, to_view, Rng, View};
use glam::DVec2;

fn check(file: &str, yaw: f64, pitch: f64, given_scale: bool) -> f64 {
    let src = std::fs::read_to_string(format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")))
        .unwrap();
    let data = bvh::parse(&src, file).unwrap();
    let skel = &data.skeleton;
    let span = skel.rest_span();
    let ppu = 500.0 / span;
    let view = View {
        camera: OrbitCamera::new(yaw, pitch),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(1);
    let step = 3;
    let worlds: Vec<_> = (0..data.frame_count())
        .step_by(step)
        .map(|f| data.world_positions(f))
        .collect();
    let obs: Vec<_> = worlds
        .iter()
        .map(|w| observe(skel, w, &view, 0.0, &mut rng))
        .collect();
    let times: Vec<f64> = (0..obs.len())
        .map(|i| i as f64 * data.frame_time * step as f64)
        .collect();
    let options = SolveOptions {
        pixels_per_unit: given_scale.then_some(ppu),
        ..Default::default()
    };
    let solved = solve_observations(skel, &obs, &times, &options).unwrap();
    let mut worst: f64 = 0.0;
    for (w, pose) in worlds.iter().zip(&solved.solution.poses) {
        let truth: Vec<_> = w.iter().map(|&p| to_view(&view, p)).collect();
        let root = pose.joints[0].unwrap();
        for (j, p) in pose.joints.iter().enumerate() {
            let p = p.expect("every joint clicked");
            let e = ((p - root) - (truth[j] - truth[0])).length();
            worst = worst.max(e / span * 1700.0);
        }
    }
    worst
}

#[test]
fn every_real_motion_comes_back_exactly_with_every_bit() {
    for file in ["dab.bvh", "jumping_jacks.bvh", "zombie.bvh"] {
        for (yaw, pitch) in [(0.0, 0.0), (35.0, 0.0), (90.0, 10.0), (-120.0, -15.0)] {
            let mm = check(file, yaw, pitch, true);
            assert!(
                mm < 0.1,
                "{file} yaw {yaw} pitch {pitch}: worst error {mm} mm"
            );
        }
    }
}

#[test]
fn the_scale_is_recovered_from_the_shot_when_not_given() {
    for file in ["dab.bvh", "jumping_jacks.bvh"] {
        let mm = check(file, 20.0, 5.0, false);
        assert!(
            mm < 1.0,
            "{file}: worst error {mm} mm with the estimated scale"
        );
    }
}
