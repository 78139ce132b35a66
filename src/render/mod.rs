//! Re-projection renders: the solved 3D motion seen from a new angle, drawn in a cel look (flat
//! fill, dark ink outline, near parts covering far ones).
//!
//! Layers: [`figure`] says what to draw for a pose (per-bone capsules today; a bound mesh plugs
//! in behind the same [`Figure`] trait), [`raster`] draws it with tiny-skia, [`output`] encodes
//! PNG and GIF. The camera is [`OrbitCamera`], the same one the terminal preview uses, and the
//! framing is a [`Viewport`]. Nothing here touches the terminal; reading a frame's picture for the
//! side-by-side panel is the only file access.

pub mod figure;
pub mod output;
pub mod raster;

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use image::RgbaImage;
use tiny_skia::{FilterQuality, Pixmap, PixmapPaint, Transform};

pub use figure::{CapsuleFigure, Figure, Primitive, Rgb, Shape};
pub use raster::Style;

use crate::error::{InputError, Result};
use crate::solve::{FrameObs, OrbitCamera, Viewport};

/// A camera and where its view lands on the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub camera: OrbitCamera,
    pub viewport: Viewport,
}

/// How the views of a shot are framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// One fixed view for the whole shot: the figure's travel shows.
    Shot,
    /// The view follows the root (same scale every frame): the figure stays in the middle.
    Follow,
    /// `Shot`, unless it would draw the figure less than half as big as `Follow` does.
    Auto,
}

impl View {
    /// The view through `camera` that frames every pose of the shot the same way (so the motion
    /// across frames shows), fitted into `size` pixels with `margin` pixels free on every side.
    pub fn fit(
        figure: &dyn Figure,
        poses: &[&[Option<DVec3>]],
        camera: OrbitCamera,
        size: DVec2,
        margin: f64,
    ) -> View {
        let mut bounds: Option<(DVec2, DVec2)> = None;
        for (lo, hi) in pose_bounds(figure, poses, &camera).into_iter().flatten() {
            bounds = Some(match bounds {
                None => (lo, hi),
                Some((a, b)) => (a.min(lo), b.max(hi)),
            });
        }
        let (lo, hi) = bounds.unwrap_or((DVec2::ZERO, DVec2::ZERO));
        View {
            camera,
            viewport: Viewport::fit(lo, hi, size, margin),
        }
    }

    /// One view per pose, framed as asked. `Follow` keeps the root (or, where it is missing, the
    /// last known one) at the same pixel, at the largest scale that shows every pose whole.
    /// Returns the views and the framing used (`Auto` resolved).
    pub fn fit_shot(
        figure: &dyn Figure,
        poses: &[&[Option<DVec3>]],
        camera: OrbitCamera,
        size: DVec2,
        margin: f64,
        framing: Framing,
    ) -> (Vec<View>, Framing) {
        let fixed = View::fit(figure, poses, camera, size, margin);
        if framing == Framing::Shot {
            return (vec![fixed; poses.len()], Framing::Shot);
        }
        let bounds = pose_bounds(figure, poses, &camera);
        let mut anchor = DVec2::ZERO;
        let mut anchors = Vec::with_capacity(poses.len());
        let mut rel: Option<(DVec2, DVec2)> = None;
        for (pose, b) in poses.iter().zip(&bounds) {
            if let Some(root) = pose.first().copied().flatten().filter(|p| p.is_finite()) {
                anchor = camera.view(root).truncate();
            } else if let Some((lo, hi)) = b {
                anchor = (*lo + *hi) * 0.5;
            }
            anchors.push(anchor);
            if let Some((lo, hi)) = b {
                let (lo, hi) = (*lo - anchor, *hi - anchor);
                rel = Some(match rel {
                    None => (lo, hi),
                    Some((a, c)) => (a.min(lo), c.max(hi)),
                });
            }
        }
        let (lo, hi) = rel.unwrap_or((DVec2::ZERO, DVec2::ZERO));
        let base = Viewport::fit(lo, hi, size, margin);
        if framing == Framing::Auto && fixed.viewport.pixels_per_unit >= 0.5 * base.pixels_per_unit
        {
            return (vec![fixed; poses.len()], Framing::Shot);
        }
        let ppu = base.pixels_per_unit;
        let views = anchors
            .iter()
            .map(|a| View {
                camera,
                viewport: Viewport {
                    pixels_per_unit: ppu,
                    center: base.center - DVec2::new(a.x * ppu, -a.y * ppu),
                },
            })
            .collect();
        (views, Framing::Follow)
    }

    /// The same view moved `dx` pixels to the right (a panel further right in the picture).
    pub fn shifted(mut self, dx: f64) -> View {
        self.viewport.center.x += dx;
        self
    }
}

/// The view-frame bounding box of every pose's primitives (`None`: nothing drawn).
fn pose_bounds(
    figure: &dyn Figure,
    poses: &[&[Option<DVec3>]],
    camera: &OrbitCamera,
) -> Vec<Option<(DVec2, DVec2)>> {
    let mut prims = Vec::new();
    poses
        .iter()
        .map(|pose| {
            prims.clear();
            figure.primitives(pose, camera, &mut prims);
            figure::bounds_of(&prims)
        })
        .collect()
}

/// Draws one pose into a picture (over what is there).
pub fn draw_pose(
    pixmap: &mut Pixmap,
    figure: &dyn Figure,
    pose: &[Option<DVec3>],
    view: &View,
    style: &Style,
) {
    let mut prims = Vec::new();
    figure.primitives(pose, &view.camera, &mut prims);
    raster::draw(pixmap, &mut prims, &view.viewport, style);
}

/// A new picture of `width` x `height` showing one pose.
pub fn render_pose(
    figure: &dyn Figure,
    pose: &[Option<DVec3>],
    view: &View,
    style: &Style,
    width: u32,
    height: u32,
) -> Option<Pixmap> {
    let mut pm = Pixmap::new(width, height)?;
    raster::clear(&mut pm, style);
    draw_pose(&mut pm, figure, pose, view, style);
    Some(pm)
}

/// The left panel of a side-by-side render.
#[derive(Debug, Clone)]
pub struct OriginalPanel {
    /// The picture of every frame of the shot, when the input has them.
    pub images: Vec<Option<PathBuf>>,
    /// The clicks of every frame (marked on the picture).
    pub clicks: Vec<FrameObs>,
    /// Where a frame with no picture shows the solved pose instead: the original camera, one
    /// view per frame (or one for all).
    pub views: Vec<View>,
}

/// Everything needed to render the frames of a shot.
pub struct RenderJob<'a> {
    pub figure: &'a dyn Figure,
    /// The solved poses of the whole shot.
    pub poses: Vec<&'a [Option<DVec3>]>,
    /// The new view of every frame (or one for all), see [`View::fit_shot`].
    pub views: Vec<View>,
    pub style: Style,
    /// One panel's size in pixels.
    pub width: u32,
    pub height: u32,
    /// Side by side: the original frame on the left, the new view on the right.
    pub original: Option<OriginalPanel>,
}

impl<'a> RenderJob<'a> {
    /// The output picture's size.
    pub fn output_size(&self) -> (u32, u32) {
        let w = if self.original.is_some() {
            self.width * 2
        } else {
            self.width
        };
        (w, self.height)
    }

    /// Renders frame `f` of the shot (an index into `poses`).
    pub fn render(&self, f: usize) -> Result<RgbaImage> {
        let (w, h) = self.output_size();
        let mut pm = Pixmap::new(w, h)
            .ok_or_else(|| InputError::new(format!("cannot make a {w}x{h} picture")))?;
        raster::clear(&mut pm, &self.style);
        let pose = self.poses.get(f).copied().unwrap_or(&[]);
        let view =
            view_at(&self.views, f).ok_or_else(|| InputError::new("nothing to render: no view"))?;
        if let Some(panel) = &self.original {
            self.draw_original(&mut pm, panel, f)?;
            draw_pose(
                &mut pm,
                self.figure,
                pose,
                &view.shifted(self.width as f64),
                &self.style,
            );
            raster::separator(&mut pm, self.width as f32, &self.style);
        } else {
            draw_pose(&mut pm, self.figure, pose, &view, &self.style);
        }
        Ok(to_image(pm))
    }

    fn draw_original(&self, pm: &mut Pixmap, panel: &OriginalPanel, f: usize) -> Result<()> {
        match panel.images.get(f).cloned().flatten() {
            Some(path) => {
                let pic = load_picture(&path)?;
                let (pw, ph) = (pic.width() as f64, pic.height() as f64);
                let s = (self.width as f64 / pw).min(self.height as f64 / ph);
                let off = DVec2::new(
                    (self.width as f64 - pw * s) * 0.5,
                    (self.height as f64 - ph * s) * 0.5,
                );
                let paint = PixmapPaint {
                    quality: FilterQuality::Bilinear,
                    ..PixmapPaint::default()
                };
                let t = Transform::from_scale(s as f32, s as f32)
                    .post_translate(off.x as f32, off.y as f32);
                pm.draw_pixmap(0, 0, pic.as_ref(), &paint, t, None);
                let r = (self.style.outline_px * 1.2).max(2.0);
                if let Some(obs) = panel.clicks.get(f) {
                    for uv in obs.points.iter().flatten() {
                        raster::dot(pm, off + *uv * s, r, [0xff, 0xe0, 0x40], &self.style);
                    }
                }
            }
            None => {
                let pose = self.poses.get(f).copied().unwrap_or(&[]);
                if let Some(view) = view_at(&panel.views, f) {
                    draw_pose(pm, self.figure, pose, &view, &self.style);
                }
            }
        }
        Ok(())
    }
}

/// The view of frame `f`: its own, or the one view for all.
fn view_at(views: &[View], f: usize) -> Option<View> {
    views.get(f).or(views.last()).copied()
}

/// Reads a frame's picture (PNG or JPEG) as a premultiplied tiny-skia picture.
pub fn load_picture(path: &Path) -> Result<Pixmap> {
    let bad = |m: String| InputError::new(m).in_file(path);
    if let Some(why) = crate::formats::picture_cut_short(path) {
        return Err(bad(format!("cannot read the frame's picture: {why}")).into());
    }
    let img = image::open(path)
        .map_err(|e| {
            // (Some of the decoders' messages end in blank lines.)
            bad(format!(
                "cannot read the frame's picture: {}",
                e.to_string().trim_end()
            ))
        })?
        .to_rgba8();
    let (w, h) = img.dimensions();
    let mut data = img.into_raw();
    for px in data.chunks_exact_mut(4) {
        let a = px[3] as u16;
        for c in &mut px[..3] {
            *c = ((*c as u16 * a + 127) / 255) as u8;
        }
    }
    let size = tiny_skia::IntSize::from_wh(w, h)
        .ok_or_else(|| bad("the frame's picture has no pixels".into()))?;
    Pixmap::from_vec(data, size)
        .ok_or_else(|| bad("the frame's picture is too large".into()).into())
}

/// A picture as an `image` buffer. The background is opaque, so premultiplied and straight
/// colours are the same.
pub fn to_image(pm: Pixmap) -> RgbaImage {
    let (w, h) = (pm.width(), pm.height());
    RgbaImage::from_raw(w, h, pm.take()).expect("a pixmap holds w*h*4 bytes")
}
