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

/// The character kitty shows a picture's cells with (its "unicode placeholders").
pub const KITTY_PLACEHOLDER: char = '\u{10EEEE}';

/// The combining marks that number a kitty placeholder's row and column (and the high byte of the
/// picture id): mark `i` stands for `i`. The table of the kitty graphics protocol
/// (rowcolumn-diacritics.txt), as ratatui-image uses it.
pub const KITTY_DIACRITICS: [char; 297] = [
    '\u{305}',
    '\u{30D}',
    '\u{30E}',
    '\u{310}',
    '\u{312}',
    '\u{33D}',
    '\u{33E}',
    '\u{33F}',
    '\u{346}',
    '\u{34A}',
    '\u{34B}',
    '\u{34C}',
    '\u{350}',
    '\u{351}',
    '\u{352}',
    '\u{357}',
    '\u{35B}',
    '\u{363}',
    '\u{364}',
    '\u{365}',
    '\u{366}',
    '\u{367}',
    '\u{368}',
    '\u{369}',
    '\u{36A}',
    '\u{36B}',
    '\u{36C}',
    '\u{36D}',
    '\u{36E}',
    '\u{36F}',
    '\u{483}',
    '\u{484}',
    '\u{485}',
    '\u{486}',
    '\u{487}',
    '\u{592}',
    '\u{593}',
    '\u{594}',
    '\u{595}',
    '\u{597}',
    '\u{598}',
    '\u{599}',
    '\u{59C}',
    '\u{59D}',
    '\u{59E}',
    '\u{59F}',
    '\u{5A0}',
    '\u{5A1}',
    '\u{5A8}',
    '\u{5A9}',
    '\u{5AB}',
    '\u{5AC}',
    '\u{5AF}',
    '\u{5C4}',
    '\u{610}',
    '\u{611}',
    '\u{612}',
    '\u{613}',
    '\u{614}',
    '\u{615}',
    '\u{616}',
    '\u{617}',
    '\u{657}',
    '\u{658}',
    '\u{659}',
    '\u{65A}',
    '\u{65B}',
    '\u{65D}',
    '\u{65E}',
    '\u{6D6}',
    '\u{6D7}',
    '\u{6D8}',
    '\u{6D9}',
    '\u{6DA}',
    '\u{6DB}',
    '\u{6DC}',
    '\u{6DF}',
    '\u{6E0}',
    '\u{6E1}',
    '\u{6E2}',
    '\u{6E4}',
    '\u{6E7}',
    '\u{6E8}',
    '\u{6EB}',
    '\u{6EC}',
    '\u{730}',
    '\u{732}',
    '\u{733}',
    '\u{735}',
    '\u{736}',
    '\u{73A}',
    '\u{73D}',
    '\u{73F}',
    '\u{740}',
    '\u{741}',
    '\u{743}',
    '\u{745}',
    '\u{747}',
    '\u{749}',
    '\u{74A}',
    '\u{7EB}',
    '\u{7EC}',
    '\u{7ED}',
    '\u{7EE}',
    '\u{7EF}',
    '\u{7F0}',
    '\u{7F1}',
    '\u{7F3}',
    '\u{816}',
    '\u{817}',
    '\u{818}',
    '\u{819}',
    '\u{81B}',
    '\u{81C}',
    '\u{81D}',
    '\u{81E}',
    '\u{81F}',
    '\u{820}',
    '\u{821}',
    '\u{822}',
    '\u{823}',
    '\u{825}',
    '\u{826}',
    '\u{827}',
    '\u{829}',
    '\u{82A}',
    '\u{82B}',
    '\u{82C}',
    '\u{82D}',
    '\u{951}',
    '\u{953}',
    '\u{954}',
    '\u{F82}',
    '\u{F83}',
    '\u{F86}',
    '\u{F87}',
    '\u{135D}',
    '\u{135E}',
    '\u{135F}',
    '\u{17DD}',
    '\u{193A}',
    '\u{1A17}',
    '\u{1A75}',
    '\u{1A76}',
    '\u{1A77}',
    '\u{1A78}',
    '\u{1A79}',
    '\u{1A7A}',
    '\u{1A7B}',
    '\u{1A7C}',
    '\u{1B6B}',
    '\u{1B6D}',
    '\u{1B6E}',
    '\u{1B6F}',
    '\u{1B70}',
    '\u{1B71}',
    '\u{1B72}',
    '\u{1B73}',
    '\u{1CD0}',
    '\u{1CD1}',
    '\u{1CD2}',
    '\u{1CDA}',
    '\u{1CDB}',
    '\u{1CE0}',
    '\u{1DC0}',
    '\u{1DC1}',
    '\u{1DC3}',
    '\u{1DC4}',
    '\u{1DC5}',
    '\u{1DC6}',
    '\u{1DC7}',
    '\u{1DC8}',
    '\u{1DC9}',
    '\u{1DCB}',
    '\u{1DCC}',
    '\u{1DD1}',
    '\u{1DD2}',
    '\u{1DD3}',
    '\u{1DD4}',
    '\u{1DD5}',
    '\u{1DD6}',
    '\u{1DD7}',
    '\u{1DD8}',
    '\u{1DD9}',
    '\u{1DDA}',
    '\u{1DDB}',
    '\u{1DDC}',
    '\u{1DDD}',
    '\u{1DDE}',
    '\u{1DDF}',
    '\u{1DE0}',
    '\u{1DE1}',
    '\u{1DE2}',
    '\u{1DE3}',
    '\u{1DE4}',
    '\u{1DE5}',
    '\u{1DE6}',
    '\u{1DFE}',
    '\u{20D0}',
    '\u{20D1}',
    '\u{20D4}',
    '\u{20D5}',
    '\u{20D6}',
    '\u{20D7}',
    '\u{20DB}',
    '\u{20DC}',
    '\u{20E1}',
    '\u{20E7}',
    '\u{20E9}',
    '\u{20F0}',
    '\u{2CEF}',
    '\u{2CF0}',
    '\u{2CF1}',
    '\u{2DE0}',
    '\u{2DE1}',
    '\u{2DE2}',
    '\u{2DE3}',
    '\u{2DE4}',
    '\u{2DE5}',
    '\u{2DE6}',
    '\u{2DE7}',
    '\u{2DE8}',
    '\u{2DE9}',
    '\u{2DEA}',
    '\u{2DEB}',
    '\u{2DEC}',
    '\u{2DED}',
    '\u{2DEE}',
    '\u{2DEF}',
    '\u{2DF0}',
    '\u{2DF1}',
    '\u{2DF2}',
    '\u{2DF3}',
    '\u{2DF4}',
    '\u{2DF5}',
    '\u{2DF6}',
    '\u{2DF7}',
    '\u{2DF8}',
    '\u{2DF9}',
    '\u{2DFA}',
    '\u{2DFB}',
    '\u{2DFC}',
    '\u{2DFD}',
    '\u{2DFE}',
    '\u{2DFF}',
    '\u{A66F}',
    '\u{A67C}',
    '\u{A67D}',
    '\u{A6F0}',
    '\u{A6F1}',
    '\u{A8E0}',
    '\u{A8E1}',
    '\u{A8E2}',
    '\u{A8E3}',
    '\u{A8E4}',
    '\u{A8E5}',
    '\u{A8E6}',
    '\u{A8E7}',
    '\u{A8E8}',
    '\u{A8E9}',
    '\u{A8EA}',
    '\u{A8EB}',
    '\u{A8EC}',
    '\u{A8ED}',
    '\u{A8EE}',
    '\u{A8EF}',
    '\u{A8F0}',
    '\u{A8F1}',
    '\u{AAB0}',
    '\u{AAB2}',
    '\u{AAB3}',
    '\u{AAB7}',
    '\u{AAB8}',
    '\u{AABE}',
    '\u{AABF}',
    '\u{AAC1}',
    '\u{FE20}',
    '\u{FE21}',
    '\u{FE22}',
    '\u{FE23}',
    '\u{FE24}',
    '\u{FE25}',
    '\u{FE26}',
    '\u{10A0F}',
    '\u{10A38}',
    '\u{1D185}',
    '\u{1D186}',
    '\u{1D187}',
    '\u{1D188}',
    '\u{1D189}',
    '\u{1D1AA}',
    '\u{1D1AB}',
    '\u{1D1AC}',
    '\u{1D1AD}',
    '\u{1D242}',
    '\u{1D243}',
    '\u{1D244}',
];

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
    if let Some(why) = crate::formats::picture_cut_short(path) {
        return Err(err(&why));
    }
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
                // A decoder panic (a malformed file can trigger one in a codec) fails this
                // picture, not the thread.
                let r = std::panic::catch_unwind(|| decode(&path)).unwrap_or_else(|p| {
                    let why = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(format!("{}: the decoder failed: {why}", path.display()))
                });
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
    /// With a serial number each.
    recent: VecDeque<(EncodedKey, u64, Protocol)>,
    serial: u64,
    last: u64,
}

impl Encoder {
    pub fn new(picker: Picker) -> Encoder {
        Encoder {
            picker,
            recent: VecDeque::new(),
            serial: 0,
            last: 0,
        }
    }

    /// Which encoding [`encode`](Self::encode) returned last: the same number, the same bytes.
    pub fn last_serial(&self) -> u64 {
        self.last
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
        if let Some(i) = self.recent.iter().position(|(k, _, _)| *k == key) {
            let e = self.recent.remove(i)?;
            self.last = e.1;
            self.recent.push_back(e);
            return self.recent.back().map(|(_, _, p)| p);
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
        self.serial += 1;
        self.last = self.serial;
        self.recent.push_back((key, self.serial, proto));
        while self.recent.len() > 4 {
            self.recent.pop_front();
        }
        self.recent.back().map(|(_, _, p)| p)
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
