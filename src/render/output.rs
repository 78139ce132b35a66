//! Encoding rendered frames: PNG files and animated GIFs.

use std::io::Write;

use image::codecs::gif::{GifEncoder, Repeat};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{Delay, Frame, ImageEncoder, RgbaImage};

use super::figure::Rgb;
use crate::error::{Error, Result};

/// A frame as PNG bytes (RGB: the renders are opaque).
pub fn encode_png(img: &RgbaImage) -> Result<Vec<u8>> {
    let rgb: Vec<u8> = img
        .as_raw()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::with_capacity(rgb.len() / 8);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            &rgb,
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Other(format!("cannot encode a PNG frame: {e}")))?;
    Ok(out)
}

/// Snaps a frame to at most 256 colours so the GIF encoder keeps it exact and fast: the given
/// colours stay as they are (up to 40 of them), every other colour goes to the nearest of a
/// 6x6x6 cube. Cel frames are mostly flat colours, so only anti-aliased edges and pictures move.
pub fn snap_for_gif(img: &mut RgbaImage, keep: &[Rgb]) {
    let keep: Vec<Rgb> = keep.iter().copied().take(40).collect();
    let level = |c: u8| -> u8 { (((c as u16) * 5 + 127) / 255 * 51) as u8 };
    let raw: &mut [u8] = img.as_mut();
    for px in raw.chunks_exact_mut(4) {
        px[3] = 255;
        let c = [px[0], px[1], px[2]];
        if keep.contains(&c) {
            continue;
        }
        px[0] = level(c[0]);
        px[1] = level(c[1]);
        px[2] = level(c[2]);
    }
}

/// Per-frame GIF delays in centiseconds for frames shown at `times` (seconds), the last one held
/// for `1 / fps`. Rounded on the running total so the animation keeps its length; at least 2 cs
/// a frame, as viewers show shorter delays slowly. The bool tells whether any frame had to be
/// held longer than its time (faster than 50 frames a second).
pub fn gif_delays(times: &[f64], fps: f64) -> (Vec<u32>, bool) {
    let n = times.len();
    let step = if fps.is_finite() && fps > 0.0 {
        1.0 / fps
    } else {
        1.0 / 24.0
    };
    let mut out = Vec::with_capacity(n);
    let mut clamped = false;
    let t0 = times.first().copied().unwrap_or(0.0);
    let mut shown: i64 = 0;
    for i in 0..n {
        let end = if i + 1 < n {
            times[i + 1] - t0
        } else {
            times[i] - t0 + step
        };
        let target = (end * 100.0).round() as i64;
        let mut d = target - shown;
        if d < 2 {
            clamped = true;
            d = 2;
        }
        shown += d;
        out.push(d as u32);
    }
    (out, clamped)
}

/// An animated GIF being written, looping forever.
pub struct GifWriter<W: Write> {
    encoder: GifEncoder<W>,
}

impl<W: Write> GifWriter<W> {
    pub fn new(w: W) -> Result<GifWriter<W>> {
        let mut encoder = GifEncoder::new_with_speed(w, 30);
        encoder
            .set_repeat(Repeat::Infinite)
            .map_err(|e| Error::Other(format!("cannot start the GIF: {e}")))?;
        Ok(GifWriter { encoder })
    }

    /// Adds a frame shown for `centiseconds`.
    pub fn push(&mut self, img: RgbaImage, centiseconds: u32) -> Result<()> {
        let frame = Frame::from_parts(img, 0, 0, Delay::from_numer_denom_ms(centiseconds * 10, 1));
        self.encoder
            .encode_frame(frame)
            .map_err(|e| Error::Other(format!("cannot write a GIF frame: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_keep_the_running_time() {
        // 24 fps: 4.1666 cs a frame, so the delays alternate and sum to the length.
        let times: Vec<f64> = (0..24).map(|i| i as f64 / 24.0).collect();
        let (d, clamped) = gif_delays(&times, 24.0);
        assert_eq!(d.iter().sum::<u32>(), 100);
        assert!(d.iter().all(|&x| x == 4 || x == 5), "{d:?}");
        assert!(!clamped);
        // 100 fps cannot be shown: every frame held 2 cs, and said so.
        let times: Vec<f64> = (0..10).map(|i| i as f64 / 100.0).collect();
        let (d, clamped) = gif_delays(&times, 100.0);
        assert!(d.iter().all(|&x| x == 2));
        assert!(clamped);
    }

    #[test]
    fn snapping_keeps_the_figure_colours_and_limits_the_rest() {
        let mut img = RgbaImage::new(64, 64);
        for (i, px) in img.pixels_mut().enumerate() {
            *px = image::Rgba([(i % 256) as u8, (i / 16 % 256) as u8, 7, 255]);
        }
        img.put_pixel(0, 0, image::Rgba([1, 2, 3, 255]));
        snap_for_gif(&mut img, &[[1, 2, 3]]);
        assert_eq!(img.get_pixel(0, 0).0, [1, 2, 3, 255]);
        let mut colours: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(colours.len() <= 256, "{}", colours.len());
    }
}
