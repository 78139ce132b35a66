//! Drawing primitives into a picture with tiny-skia: flat fill, dark ink outline, far to near.

use glam::{DVec2, DVec3};
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Stroke, Transform,
};

use super::figure::{Primitive, Rgb, Shape};
use crate::solve::Viewport;

/// How things are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    pub background: Rgb,
    pub ink: Rgb,
    /// Outline width in pixels (0: none).
    pub outline_px: f32,
    pub anti_alias: bool,
}

impl Style {
    /// The default look for a picture of this size: paper background, near-black ink, an outline
    /// about 0.6 % of the picture's smaller side (at least 1 pixel).
    pub fn for_size(width: u32, height: u32) -> Style {
        Style {
            background: [0xfb, 0xf7, 0xef],
            ink: [0x2a, 0x22, 0x1c],
            outline_px: (0.006 * width.min(height) as f32).max(1.0),
            anti_alias: true,
        }
    }
}

fn colour(c: Rgb) -> Color {
    Color::from_rgba8(c[0], c[1], c[2], 255)
}

fn paint(c: Rgb, anti_alias: bool) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(colour(c));
    p.anti_alias = anti_alias;
    p
}

/// Fills the picture with the background colour.
pub fn clear(pixmap: &mut Pixmap, style: &Style) {
    pixmap.fill(colour(style.background));
}

/// Draws primitives far to near (sorting them by depth, stable for ties).
pub fn draw(pixmap: &mut Pixmap, prims: &mut [Primitive], viewport: &Viewport, style: &Style) {
    prims.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let stroke = Stroke {
        width: style.outline_px,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    let ink = paint(style.ink, style.anti_alias);
    for p in prims.iter() {
        let Some(path) = shape_path(&p.shape, viewport) else {
            continue;
        };
        pixmap.fill_path(
            &path,
            &paint(p.fill, style.anti_alias),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
        if p.outline && style.outline_px > 0.0 {
            pixmap.stroke_path(&path, &ink, &stroke, Transform::identity(), None);
        }
    }
}

/// Farthest a drawn path may reach from the picture's origin, pixels. tiny-skia's fixed-point
/// edges lose their precision (and its debug checks fail) from about 1e9; pictures are at most
/// 8192 pixels wide, and nothing a fitted view shows comes near this. Beyond it, a shape is left
/// out (only absurd inputs put one there: a figure drawn 1e300 units from its own root).
pub const MAX_PIXEL: f32 = 1e6;

/// The path, when it stays within [`MAX_PIXEL`] of the origin.
fn within_reach(path: Path) -> Option<Path> {
    let b = path.bounds();
    (b.left() >= -MAX_PIXEL
        && b.top() >= -MAX_PIXEL
        && b.right() <= MAX_PIXEL
        && b.bottom() <= MAX_PIXEL)
        .then_some(path)
}

/// Draws a filled dot with an ink rim at a pixel (keypoint marks).
pub fn dot(pixmap: &mut Pixmap, at: DVec2, radius: f32, fill: Rgb, style: &Style) {
    let Some(path) =
        PathBuilder::from_circle(at.x as f32, at.y as f32, radius).and_then(within_reach)
    else {
        return;
    };
    pixmap.fill_path(
        &path,
        &paint(fill, style.anti_alias),
        FillRule::Winding,
        Transform::identity(),
        None,
    );
    let stroke = Stroke {
        width: (radius * 0.4).max(1.0),
        ..Stroke::default()
    };
    pixmap.stroke_path(
        &path,
        &paint(style.ink, style.anti_alias),
        &stroke,
        Transform::identity(),
        None,
    );
}

/// A vertical ink line at pixel column `x` (the side-by-side separator).
pub fn separator(pixmap: &mut Pixmap, x: f32, style: &Style) {
    let h = pixmap.height() as f32;
    if let Some(r) = tiny_skia::Rect::from_xywh(x - 1.0, 0.0, 2.0, h) {
        pixmap.fill_rect(r, &paint(style.ink, false), Transform::identity(), None);
    }
}

/// The outline of a shape in pixels; `None` for a shape with nothing to draw or one reaching
/// beyond [`MAX_PIXEL`].
pub fn shape_path(shape: &Shape, viewport: &Viewport) -> Option<Path> {
    let px = |q: DVec2| viewport.to_pixel(DVec3::new(q.x, q.y, 0.0));
    let ppu = viewport.pixels_per_unit;
    let path = match shape {
        Shape::Capsule { a, ra, b, rb } => capsule_path(px(*a), ra * ppu, px(*b), rb * ppu),
        Shape::Polygon(points) => {
            let mut pb = PathBuilder::new();
            let mut it = points.iter().map(|&q| px(q));
            let first = it.next()?;
            pb.move_to(first.x as f32, first.y as f32);
            for q in it {
                pb.line_to(q.x as f32, q.y as f32);
            }
            pb.close();
            pb.finish()
        }
    };
    path.and_then(within_reach)
}

/// The convex hull of the disc of radius `ra` at `a` and the disc of radius `rb` at `b` (pixels):
/// the two outer tangent lines and the two far arcs.
pub fn capsule_path(a: DVec2, ra: f64, b: DVec2, rb: f64) -> Option<Path> {
    let (ra, rb) = (ra.max(0.0), rb.max(0.0));
    let d = a.distance(b);
    if !(d.is_finite() && ra.is_finite() && rb.is_finite()) {
        return None;
    }
    if d <= (ra - rb).abs() + 1e-9 {
        // One disc holds the other.
        let (c, r) = if ra >= rb { (a, ra) } else { (b, rb) };
        return PathBuilder::from_circle(c.x as f32, c.y as f32, r.max(1e-3) as f32);
    }
    let u = (b - a) / d;
    let theta = u.y.atan2(u.x);
    // The tangent's normal n makes n.u = (ra - rb) / d.
    let beta = ((ra - rb) / d).clamp(-1.0, 1.0).acos();
    let at = |c: DVec2, r: f64, ang: f64| c + r * DVec2::new(ang.cos(), ang.sin());
    let mut pb = PathBuilder::new();
    let start = at(a, ra, theta + beta);
    pb.move_to(start.x as f32, start.y as f32);
    let p = at(b, rb, theta + beta);
    pb.line_to(p.x as f32, p.y as f32);
    arc(&mut pb, b, rb, theta + beta, -2.0 * beta);
    let p = at(a, ra, theta - beta);
    pb.line_to(p.x as f32, p.y as f32);
    arc(
        &mut pb,
        a,
        ra,
        theta - beta,
        -(2.0 * std::f64::consts::PI - 2.0 * beta),
    );
    pb.close();
    pb.finish()
}

/// Appends a circular arc (the pen is at its start) as cubic Béziers of at most 90 degrees.
fn arc(pb: &mut PathBuilder, c: DVec2, r: f64, start: f64, sweep: f64) {
    if r <= 0.0 || sweep == 0.0 {
        return;
    }
    let n = (sweep.abs() / std::f64::consts::FRAC_PI_2).ceil().max(1.0) as usize;
    let step = sweep / n as f64;
    let k = 4.0 / 3.0 * (step / 4.0).tan();
    let mut a0 = start;
    for _ in 0..n {
        let a1 = a0 + step;
        let (s0, c0) = a0.sin_cos();
        let (s1, c1) = a1.sin_cos();
        let p0 = c + r * DVec2::new(c0, s0);
        let p1 = c + r * DVec2::new(c1, s1);
        let c0p = p0 + k * r * DVec2::new(-s0, c0);
        let c1p = p1 - k * r * DVec2::new(-s1, c1);
        pb.cubic_to(
            c0p.x as f32,
            c0p.y as f32,
            c1p.x as f32,
            c1p.y as f32,
            p1.x as f32,
            p1.y as f32,
        );
        a0 = a1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(path: &Path, w: u32, h: u32) -> usize {
        let mut pm = Pixmap::new(w, h).unwrap();
        let mut p = Paint::default();
        p.set_color(Color::BLACK);
        p.anti_alias = false;
        pm.fill_path(path, &p, FillRule::Winding, Transform::identity(), None);
        pm.pixels().iter().filter(|c| c.alpha() > 0).count()
    }

    #[test]
    fn a_capsule_covers_the_hull_of_its_discs() {
        // Equal radii: a stadium of area pi r^2 + 2 r d.
        let path =
            capsule_path(DVec2::new(30.0, 50.0), 10.0, DVec2::new(70.0, 50.0), 10.0).unwrap();
        let area = filled(&path, 100, 100) as f64;
        let want = std::f64::consts::PI * 100.0 + 2.0 * 10.0 * 40.0;
        assert!((area - want).abs() / want < 0.02, "{area} vs {want}");
        // A disc hidden in the other: just the big disc.
        let path = capsule_path(DVec2::new(50.0, 50.0), 20.0, DVec2::new(52.0, 50.0), 5.0).unwrap();
        let area = filled(&path, 100, 100) as f64;
        let want = std::f64::consts::PI * 400.0;
        assert!((area - want).abs() / want < 0.02, "{area} vs {want}");
        // Tapered, either way round, the same area.
        let a = capsule_path(DVec2::new(20.0, 20.0), 12.0, DVec2::new(70.0, 60.0), 4.0).unwrap();
        let b = capsule_path(DVec2::new(70.0, 60.0), 4.0, DVec2::new(20.0, 20.0), 12.0).unwrap();
        let (fa, fb) = (filled(&a, 100, 100), filled(&b, 100, 100));
        assert!(
            (fa as f64 - fb as f64).abs() < 0.01 * fa as f64,
            "{fa} vs {fb}"
        );
    }
}
