//! Pictures: decoded lazily on a worker thread into a bounded cache, the neighbours of the current
//! frame prefetched; and the terminal encodings (ratatui-image protocols) of what is on screen,
//! cached so a keystroke that does not change the picture costs nothing to redraw.

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};

use image::{DynamicImage, RgbImage};
use ratatui::layout::Size;
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::halfblocks::Halfblocks;
use ratatui_image::protocol::Protocol;
use ratatui_image::Resize;

/// Decoded pictures kept at most (1920x1080 RGB is 6 MB each).
pub const CACHE_PICTURES: usize = 12;

#[derive(Default)]
struct Shared {
    cache: HashMap<PathBuf, Arc<RgbImage>>,
    /// Most recently used last.
    order: VecDeque<PathBuf>,
    failed: HashMap<PathBuf, String>,
    wanted: VecDeque<PathBuf>,
    /// Being decoded now.
    busy: Option<PathBuf>,
    stop: bool,
    /// Bumped when a picture arrives (the UI redraws).
    arrivals: u64,
}

impl Shared {
    fn insert(&mut self, p: PathBuf, img: Arc<RgbImage>) {
        self.order.retain(|q| q != &p);
        self.order.push_back(p.clone());
        self.cache.insert(p, img);
        while self.order.len() > CACHE_PICTURES {
            if let Some(old) = self.order.pop_front() {
                self.cache.remove(&old);
            }
        }
        self.arrivals += 1;
    }
}

/// The picture cache. With a worker, `get` never blocks; without (tests), it decodes at once.
pub struct Images {
    shared: Arc<(Mutex<Shared>, Condvar)>,
    worker: Option<std::thread::JoinHandle<()>>,
}

/// Reads a picture, flattening transparency onto white (drawings are often on clear paper).
pub fn decode(path: &Path) -> Result<RgbImage, String> {
    let err =
        |e: &dyn std::fmt::Display| format!("{}: {}", path.display(), e.to_string().trim_end());
    let img = image::ImageReader::open(path)
        .map_err(|e| err(&e))?
        .with_guessed_format()
        .map_err(|e| err(&e))?
        .decode()
        .map_err(|e| err(&e))?;
    Ok(match img {
        DynamicImage::ImageRgb8(i) => i,
        other if other.color().has_alpha() => {
            let rgba = other.to_rgba8();
            let mut out = RgbImage::new(rgba.width(), rgba.height());
            for (o, p) in out.pixels_mut().zip(rgba.pixels()) {
                let a = p[3] as u32;
                for c in 0..3 {
                    o[c] = ((p[c] as u32 * a + 255 * (255 - a)) / 255) as u8;
                }
            }
            out
        }
        other => other.to_rgb8(),
    })
}

impl Images {
    /// A cache that decodes on a background thread.
    pub fn threaded() -> Images {
        let shared = Arc::new((Mutex::new(Shared::default()), Condvar::new()));
        let s2 = shared.clone();
        let worker = std::thread::Builder::new()
            .name("celcap-images".into())
            .spawn(move || loop {
                let path = {
                    let (m, cv) = &*s2;
                    let Ok(mut g) = m.lock() else { return };
                    loop {
                        if g.stop {
                            return;
                        }
                        if let Some(p) = g.wanted.pop_front() {
                            if g.cache.contains_key(&p) || g.failed.contains_key(&p) {
                                continue;
                            }
                            g.busy = Some(p.clone());
                            break p;
                        }
                        g = match cv.wait(g) {
                            Ok(g) => g,
                            Err(_) => return,
                        };
                    }
                };
                let r = decode(&path);
                let (m, _) = &*s2;
                let Ok(mut g) = m.lock() else { return };
                g.busy = None;
                match r {
                    Ok(img) => g.insert(path, Arc::new(img)),
                    Err(e) => {
                        g.failed.insert(path, e);
                        g.arrivals += 1;
                    }
                }
            })
            .ok();
        Images { shared, worker }
    }

    /// A cache that decodes when asked (no thread).
    pub fn synchronous() -> Images {
        Images {
            shared: Arc::new((Mutex::new(Shared::default()), Condvar::new())),
            worker: None,
        }
    }

    /// The picture if decoded (touching it in the cache); without a worker, decodes it now.
    pub fn get(&self, path: &Path) -> Option<Arc<RgbImage>> {
        let (m, _) = &*self.shared;
        {
            let mut g = m.lock().ok()?;
            if let Some(i) = g.cache.get(path).cloned() {
                g.order.retain(|q| q != path);
                g.order.push_back(path.to_path_buf());
                return Some(i);
            }
            if self.worker.is_some() || g.failed.contains_key(path) {
                return None;
            }
        }
        let r = decode(path);
        let mut g = m.lock().ok()?;
        match r {
            Ok(img) => {
                let img = Arc::new(img);
                g.insert(path.to_path_buf(), img.clone());
                Some(img)
            }
            Err(e) => {
                g.failed.insert(path.to_path_buf(), e);
                None
            }
        }
    }

    /// Why a picture could not be read, if it could not.
    pub fn error(&self, path: &Path) -> Option<String> {
        self.shared.0.lock().ok()?.failed.get(path).cloned()
    }

    /// Asks for these pictures, most wanted first (replaces what was asked before).
    pub fn want(&self, paths: Vec<PathBuf>) {
        if self.worker.is_none() {
            return;
        }
        let (m, cv) = &*self.shared;
        if let Ok(mut g) = m.lock() {
            // Only what is not there yet; the worker is woken only when that changes (waking it
            // on every keystroke costs the UI thread a scheduler slice on a busy machine).
            let missing: VecDeque<PathBuf> = paths
                .into_iter()
                .filter(|p| {
                    !g.cache.contains_key(p)
                        && !g.failed.contains_key(p)
                        && g.busy.as_ref() != Some(p)
                })
                .collect();
            if missing != g.wanted {
                let wake = !missing.is_empty();
                g.wanted = missing;
                if wake {
                    cv.notify_all();
                }
            }
        }
    }

    /// A counter that changes when a picture arrives.
    pub fn arrivals(&self) -> u64 {
        self.shared.0.lock().map(|g| g.arrivals).unwrap_or(0)
    }

    pub fn cached(&self) -> usize {
        self.shared.0.lock().map(|g| g.cache.len()).unwrap_or(0)
    }
}

impl Drop for Images {
    fn drop(&mut self) {
        let (m, cv) = &*self.shared;
        if let Ok(mut g) = m.lock() {
            g.stop = true;
        }
        cv.notify_all();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// What an encoded picture shows.
#[derive(Debug, Clone, PartialEq)]
struct EncodedKey {
    path: PathBuf,
    region: [i64; 4],
    cols: u16,
    rows: u16,
}

/// Encodes the visible part of a picture for the terminal, keeping the last few encodings.
pub struct Encoder {
    pub picker: Picker,
    recent: VecDeque<(EncodedKey, Protocol)>,
}

impl Encoder {
    pub fn new(picker: Picker) -> Encoder {
        Encoder {
            picker,
            recent: VecDeque::new(),
        }
    }

    pub fn halfblocks() -> Encoder {
        Encoder::new(Picker::halfblocks())
    }

    pub fn font(&self) -> (u16, u16) {
        let f = self.picker.font_size();
        (f.width.max(1), f.height.max(1))
    }

    /// The protocol for `region` (image pixels) of a picture shown in `cols` x `rows` cells.
    pub fn encode(
        &mut self,
        path: &Path,
        img: &RgbImage,
        region: [f64; 4],
        cols: u16,
        rows: u16,
    ) -> Option<&Protocol> {
        if cols == 0 || rows == 0 || img.width() == 0 || img.height() == 0 {
            return None;
        }
        let key = EncodedKey {
            path: path.to_path_buf(),
            region: region.map(|x| (x * 4.0).round() as i64),
            cols,
            rows,
        };
        if let Some(i) = self.recent.iter().position(|(k, _)| *k == key) {
            let e = self.recent.remove(i)?;
            self.recent.push_back(e);
            return self.recent.back().map(|(_, p)| p);
        }
        let x0 = (region[0].floor().max(0.0) as u32).min(img.width() - 1);
        let y0 = (region[1].floor().max(0.0) as u32).min(img.height() - 1);
        let w = (region[2].ceil().max(1.0) as u32).min(img.width() - x0);
        let h = (region[3].ceil().max(1.0) as u32).min(img.height() - y0);
        let crop = image::imageops::crop_imm(img, x0, y0, w, h).to_image();
        let proto = match self.picker.protocol_type() {
            ProtocolType::Halfblocks => {
                let (tw, th) = (cols as u32, rows as u32 * 2);
                let small = resize_to(&crop, tw, th);
                Protocol::Halfblocks(
                    Halfblocks::new(DynamicImage::ImageRgb8(small), Size::new(cols, rows)).ok()?,
                )
            }
            _ => {
                let (fw, fh) = self.font();
                let (tw, th) = (cols as u32 * fw as u32, rows as u32 * fh as u32);
                let small = resize_to(&crop, tw, th);
                self.picker
                    .new_protocol(
                        DynamicImage::ImageRgb8(small),
                        Size::new(cols, rows),
                        Resize::Fit(None),
                    )
                    .ok()?
            }
        };
        self.recent.push_back((key, proto));
        while self.recent.len() > 4 {
            self.recent.pop_front();
        }
        self.recent.back().map(|(_, p)| p)
    }
}

/// Area-averaging downscale (fast), or a smooth upscale for a magnified region.
fn resize_to(img: &RgbImage, w: u32, h: u32) -> RgbImage {
    if img.width() == w && img.height() == h {
        return img.clone();
    }
    if w <= img.width() && h <= img.height() {
        image::imageops::thumbnail(img, w, h)
    } else {
        image::imageops::resize(img, w, h, image::imageops::FilterType::Triangle)
    }
}
