//! `celcap synth`: 2D keypoints from a BVH motion seen from a chosen angle. For testing a
//! pipeline, benchmarks and examples: the clicks an animator would make on a perfect drawing.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use glam::{DVec2, DVec3};

use crate::error::{InputError, Result};
use crate::formats::keypoints::KeypointsFile;
use crate::formats::read_text;
use crate::skeleton::bvh;
use crate::solve::OrbitCamera;
use crate::synth::{observe, stand_upright, Rng, View};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Bits {
    /// Every near/far bit in every frame.
    All,
    /// Bits in the first frame only.
    First,
    /// No bits.
    None,
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// A BVH file with motion.
    pub bvh: PathBuf,
    /// View yaw in degrees (the figure turns about the vertical axis).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f64,
    /// View pitch in degrees (positive looks down).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub pitch: f64,
    /// The figure's rest span on screen, in pixels.
    #[arg(long, default_value_t = 500.0)]
    pub span_px: f64,
    /// Gaussian click noise, pixels (standard deviation).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Which near/far bits to include.
    #[arg(long, value_enum, default_value_t = Bits::All)]
    pub bits: Bits,
    /// Keep every Nth frame of the motion.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Leave out pixels_per_unit (the solver must estimate it).
    #[arg(long)]
    pub no_scale: bool,
    /// Random seed for the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output file (stdout if absent).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(a: &SynthArgs) -> Result<()> {
    if a.every == 0
        || !(a.span_px.is_finite() && a.span_px > 0.0)
        || !(a.noise.is_finite() && a.noise >= 0.0)
    {
        return Err(InputError::new(
            "--every must be at least 1, --span-px positive, --noise not negative",
        )
        .into());
    }
    let src = read_text(&a.bvh)?;
    let stem = a.bvh.file_stem().and_then(|s| s.to_str()).unwrap_or("bvh");
    let data = bvh::parse(&src, stem).map_err(|e| e.in_file(&a.bvh))?;
    if let Some(e) = &data.motion_error {
        return Err(InputError::new(format!("its motion cannot be read: {e}"))
            .in_file(&a.bvh)
            .into());
    }
    let skel = &data.skeleton;
    let ppu = a.span_px / skel.rest_span().max(1e-12);
    let view = View {
        camera: OrbitCamera::new(a.yaw, a.pitch),
        pixels_per_unit: ppu,
        center: DVec2::new(960.0, 540.0),
    };
    let mut rng = Rng::new(a.seed);
    let mut worlds: Vec<Vec<DVec3>> = (0..data.frame_count())
        .step_by(a.every)
        .map(|f| data.world_positions(f))
        .collect();
    // Stood upright (z-up motion capture too): the yaw turns the figure about its vertical axis.
    stand_upright(skel, &mut worlds);
    let mut frames = Vec::new();
    for (k, w) in worlds.iter().enumerate() {
        let mut o = observe(skel, w, &view, a.noise, &mut rng);
        if a.bits == Bits::None || (a.bits == Bits::First && k > 0) {
            o.depth.iter_mut().for_each(|d| *d = None);
        }
        frames.push(o);
    }
    let fps = 1.0 / (data.frame_time * a.every as f64);
    let mut file =
        KeypointsFile::from_observations(skel, &frames, Some(fps), (!a.no_scale).then_some(ppu));
    file.image_size = Some([1920.0, 1080.0]);
    super::write_output(a.output.as_deref(), &(file.to_json() + "\n"))
}
