//! Encoding rendered frames: PNG files and animated GIFs.

use std::io::Write;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbaImage};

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

/// The one palette of a GIF animation: the figure's own colours exactly (up to 40 of them), then
/// a 6x6x6 colour cube for everything else (anti-aliased edges, pictures). Cel frames are mostly
/// flat colours, so only edges and pictures move; indexing a pixel is a comparison or arithmetic,
/// and every frame shares the palette, so frames are encoded in parallel.
#[derive(Debug, Clone, PartialEq)]
pub struct GifPalette {
    keep: Vec<Rgb>,
}

impl GifPalette {
    pub fn new(keep: &[Rgb]) -> GifPalette {
        let mut k: Vec<Rgb> = Vec::new();
        for &c in keep {
            if !k.contains(&c) && k.len() < 40 {
                k.push(c);
            }
        }
        GifPalette { keep: k }
    }

    /// The palette, `[r, g, b, ...]`.
    pub fn rgb(&self) -> Vec<u8> {
        let mut out: Vec<u8> = self.keep.iter().flatten().copied().collect();
        for r in 0..6u8 {
            for g in 0..6u8 {
                for b in 0..6u8 {
                    out.extend([r * 51, g * 51, b * 51]);
                }
            }
        }
        out
    }

    /// The palette index of every pixel.
    pub fn index(&self, img: &RgbaImage) -> Vec<u8> {
        let level = |c: u8| -> usize { ((c as usize) * 5 + 127) / 255 };
        let base = self.keep.len();
        let mut last: Option<([u8; 3], u8)> = None;
        img.as_raw()
            .chunks_exact(4)
            .map(|p| {
                let c = [p[0], p[1], p[2]];
                if let Some((lc, li)) = last {
                    if lc == c {
                        return li;
                    }
                }
                let i = match self.keep.iter().position(|&k| k == c) {
                    Some(i) => i,
                    None => base + level(c[0]) * 36 + level(c[1]) * 6 + level(c[2]),
                } as u8;
                last = Some((c, i));
                i
            })
            .collect()
    }

    /// A GIF frame of `img` shown for `centiseconds`, compressed (safe to call on any thread).
    pub fn frame(&self, img: &RgbaImage, centiseconds: u32) -> Result<gif::Frame<'static>> {
        let (w, h) = dims(img.width(), img.height())?;
        let mut f = gif::Frame::from_indexed_pixels(w, h, self.index(img), None);
        f.delay = centiseconds.min(u16::MAX as u32) as u16;
        f.make_lzw_pre_encoded();
        Ok(f)
    }
}

fn dims(w: u32, h: u32) -> Result<(u16, u16)> {
    match (u16::try_from(w), u16::try_from(h)) {
        (Ok(w), Ok(h)) => Ok((w, h)),
        _ => Err(Error::Other(format!(
            "a GIF is at most 65535 pixels a side ({w}x{h} asked)"
        ))),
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
        // Saturating: times far apart (or infinite, from an fps near 0) hold a frame as long as
        // a GIF can; `as` maps NaN to 0 and infinities to the ends of i64.
        let target = (end * 100.0).round() as i64;
        let mut d = target.saturating_sub(shown);
        if d < 2 {
            clamped = true;
            d = 2;
        }
        shown = shown.saturating_add(d);
        out.push(d.min(u32::MAX as i64) as u32);
    }
    (out, clamped)
}

/// An animated GIF being written, looping forever, with one global palette.
pub struct GifWriter<W: Write> {
    encoder: gif::Encoder<W>,
}

impl<W: Write> GifWriter<W> {
    pub fn new(w: W, width: u32, height: u32, palette: &GifPalette) -> Result<GifWriter<W>> {
        let (width, height) = dims(width, height)?;
        let bad = |e: gif::EncodingError| Error::Other(format!("cannot start the GIF: {e}"));
        let mut encoder = gif::Encoder::new(w, width, height, &palette.rgb()).map_err(bad)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(bad)?;
        Ok(GifWriter { encoder })
    }

    /// Adds a frame made by [`GifPalette::frame`].
    pub fn push(&mut self, frame: &gif::Frame<'_>) -> Result<()> {
        self.encoder
            .write_lzw_pre_encoded_frame(frame)
            .map_err(|e| Error::Other(format!("cannot write a GIF frame: {e}")))
    }

    /// Ends the file and gives the writer back.
    pub fn finish(self) -> Result<W> {
        self.encoder
            .into_inner()
            .map_err(|e| Error::Other(format!("cannot end the GIF: {e}")))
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
    fn the_palette_keeps_the_figure_colours_and_holds_the_rest() {
        let mut img = RgbaImage::new(64, 64);
        for (i, px) in img.pixels_mut().enumerate() {
            *px = image::Rgba([(i % 256) as u8, (i / 16 % 256) as u8, 7, 255]);
        }
        img.put_pixel(0, 0, image::Rgba([1, 2, 3, 255]));
        img.put_pixel(1, 0, image::Rgba([1, 2, 3, 255]));
        let pal = GifPalette::new(&[[9, 9, 9], [1, 2, 3], [9, 9, 9]]);
        let rgb = pal.rgb();
        assert_eq!(rgb.len(), 3 * (2 + 216));
        let idx = pal.index(&img);
        assert_eq!(idx[0], 1);
        assert_eq!(idx[1], 1);
        // Every other pixel goes to the nearest cube colour (at most 25.5 away per channel).
        for (i, p) in img.pixels().enumerate().skip(2) {
            let k = idx[i] as usize;
            assert!(k >= 2);
            for c in 0..3 {
                assert!(
                    (rgb[3 * k + c] as i32 - p[c] as i32).abs() <= 26,
                    "{p:?} -> {k}"
                );
            }
        }
        // A whole GIF from them reads back with its frames.
        let mut w = GifWriter::new(Vec::new(), 64, 64, &pal).unwrap();
        w.push(&pal.frame(&img, 7).unwrap()).unwrap();
        w.push(&pal.frame(&img, 7).unwrap()).unwrap();
        let bytes = w.finish().unwrap();
        use image::AnimationDecoder;
        let frames = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes))
            .unwrap()
            .into_frames()
            .collect_frames()
            .unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].buffer().get_pixel(0, 0).0, [1, 2, 3, 255]);
        assert_eq!(frames[0].delay().numer_denom_ms(), (70, 1));
    }
}
