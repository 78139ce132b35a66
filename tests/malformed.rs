//! The corpus of malformed inputs under `tests/data/bad/<kind>/`: every file must give a clear
//! error naming the file, exit status 2, and no panic, and write nothing. Each kind is read by
//! every command that reads that format: a mesh (`obj`) by `celcap export --mesh`, a frame's
//! picture (`images`) by `celcap render --side-by-side` to a PNG, a GIF and a folder of frames,
//! from a session over the picture.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

mod common;
use common::png_chunk;

/// A small, valid keypoints file for the human skeleton (what an OBJ mesh is exported with).
const KEYPOINTS: &str = r#"{"format": "celcap-keypoints/1", "frames": [{"index": 0, "joints": {"Hips": [500, 500], "Spine": [500, 440], "Chest": [502, 380], "Neck": [503, 330], "LeftHip": [540, 510], "LeftKnee": [545, 640]}}]}"#;

/// The command lines that read a file of each kind (the file is appended), writing to `out`;
/// files they need are made in `dir`.
fn commands_for(kind: &str, dir: &Path, out: &Path) -> Option<Vec<Vec<String>>> {
    let out = out.to_string_lossy().to_string();
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    Some(match kind {
        "skeleton" => vec![v(&["skeleton", "check"])],
        "keypoints" => vec![v(&["solve", "--skeleton", "human", "-o", &out])],
        "bvh" => vec![v(&["synth", "-o", &out])],
        "session" => vec![v(&["solve", "-o", &out])],
        "import" => vec![v(&["import", "--skeleton", "human", "-o", &out])],
        "gltf" => vec![v(&["skeleton", "check"])],
        "obj" => {
            let kp = dir.join("shot.json");
            std::fs::write(&kp, KEYPOINTS).unwrap();
            let kp = kp.to_string_lossy().to_string();
            ["glb", "gltf"]
                .iter()
                .map(|f| {
                    v(&[
                        "export",
                        "--quiet",
                        &kp,
                        "--skeleton",
                        "human",
                        "--format",
                        f,
                        "-o",
                        &out,
                        "--mesh",
                    ])
                })
                .collect()
        }
        // The picture is given through a session over it (see `session_over`).
        "images" => ["out.png", "out.gif", "frames"]
            .iter()
            .map(|target| {
                let o = Path::new(&out).with_file_name(target);
                v(&[
                    "render",
                    "--side-by-side",
                    "--size",
                    "64x64",
                    "-o",
                    &o.to_string_lossy(),
                ])
            })
            .collect(),
        _ => return None,
    })
}

/// A one-frame session in `dir` over a copy of `picture`; its path.
fn session_over(dir: &Path, picture: &Path) -> PathBuf {
    let name = picture.file_name().unwrap().to_string_lossy().to_string();
    std::fs::copy(picture, dir.join(&name)).unwrap();
    let s = dir.join("shot.yaml");
    std::fs::write(
        &s,
        format!(
            "format: celcap-session/1\nskeleton: human\nsource:\n  frames: {name}\n  fps: 24.0\nframes:\n  0:\n    key: true\n    joints:\n      Hips: 10.0 10.0\n      Spine: 10.0 8.0\n# end of celcap session\n"
        ),
    )
    .unwrap();
    s
}

/// Whether a run wrote something under `dir`'s outputs (`out*`, `frames/` with anything in it).
fn written(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let frames = name == "frames" && std::fs::read_dir(&p).unwrap().next().is_some();
        if name.starts_with("out") || frames {
            found.push(name);
        }
    }
    found
}

#[test]
fn every_malformed_input_is_refused_cleanly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let mut count = 0;
    let mut kinds: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    kinds.sort();
    for kind_dir in kinds {
        let kind = kind_dir.file_name().unwrap().to_string_lossy().to_string();
        let mut files: Vec<_> = std::fs::read_dir(&kind_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("out");
            let Some(commands) = commands_for(&kind, dir.path(), &out) else {
                panic!("tests/data/bad/{kind}: no command reads this kind; add it to commands_for");
            };
            let input = if kind == "images" {
                session_over(dir.path(), &file)
            } else {
                file.clone()
            };
            let name = file.file_name().unwrap().to_string_lossy();
            for args in commands {
                let output = Command::cargo_bin("celcap")
                    .unwrap()
                    .args(&args)
                    .arg(&input)
                    .output()
                    .unwrap();
                let stderr = String::from_utf8_lossy(&output.stderr);
                let what = format!("{kind}/{name} ({})", args[..2].join(" "));
                assert_eq!(
                    output.status.code(),
                    Some(2),
                    "{what}: exit {:?}, stderr: {stderr}",
                    output.status.code()
                );
                assert!(
                    stderr.contains(name.as_ref()),
                    "{what}: the message must name the file: {stderr}"
                );
                assert!(!stderr.contains("panicked"), "{what}: panicked: {stderr}");
                let w = written(dir.path());
                assert!(w.is_empty(), "{what}: wrote {w:?}");
            }
            count += 1;
        }
    }
    assert!(
        count >= 30,
        "the corpus has {count} files; keep at least 30"
    );
}

/// Writes the pictures of `tests/data/bad/images/` (run once, the files are committed):
/// `cargo test --test malformed -- --ignored regenerate_bad_pictures`. They start from a small
/// real picture: the mask of `drawings/char1` (MIT, see `tests/data/LICENSE-AnimatedDrawings.txt`)
/// scaled to 24x24.
#[test]
#[ignore]
fn regenerate_bad_pictures() {
    use image::codecs::jpeg::JpegEncoder;
    use image::codecs::png::PngEncoder;
    use image::ImageEncoder;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let dir = data.join("bad/images");
    std::fs::create_dir_all(&dir).unwrap();
    let small = image::open(data.join("drawings/char1/mask.png"))
        .unwrap()
        .resize_exact(24, 24, image::imageops::FilterType::Triangle)
        .to_rgb8();
    let mut png = Vec::new();
    PngEncoder::new(&mut png)
        .write_image(&small, 24, 24, image::ExtendedColorType::Rgb8)
        .unwrap();
    let mut jpg = Vec::new();
    JpegEncoder::new_with_quality(&mut jpg, 80)
        .write_image(&small, 24, 24, image::ExtendedColorType::Rgb8)
        .unwrap();
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();

    write("truncated.png", &png[..png.len() / 2]);
    // The IDAT chunk's CRC, one bit wrong.
    let mut bad_crc = png.clone();
    let idat = bad_crc.windows(4).position(|w| w == b"IDAT").unwrap();
    let len = u32::from_be_bytes(bad_crc[idat - 4..idat].try_into().unwrap()) as usize;
    bad_crc[idat + 4 + len] ^= 0x01;
    write("bad_crc.png", &bad_crc);
    // A decompression bomb: the header claims 100000 x 100000 RGBA (40 GB), the data is a few
    // bytes of deflate.
    let mut bomb = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut ihdr = Vec::new();
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]);
    png_chunk(&mut bomb, b"IHDR", &ihdr);
    png_chunk(
        &mut bomb,
        b"IDAT",
        &[0x78, 0x9c, 0x63, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01],
    );
    png_chunk(&mut bomb, b"IEND", &[]);
    write("bomb.png", &bomb);
    // Zero pixels wide.
    let mut zero = png[..8].to_vec();
    let mut ihdr = png[16..29].to_vec();
    ihdr[..4].copy_from_slice(&0u32.to_be_bytes());
    png_chunk(&mut zero, b"IHDR", &ihdr);
    zero.extend_from_slice(&png[33..]);
    write("zero_width.png", &zero);
    write("empty.png", b"");
    write("fake.jpg", b"\xff\xd8\xff\xe0 this is not a JPEG at all");
    write("truncated.jpg", &jpg[..jpg.len() / 2]);
    // Cut inside the image data, past every header: the decoder alone fills the rest with grey.
    write("truncated_in_scan.jpg", &jpg[..jpg.len() - 40]);
    // A JPEG whose frame header claims 65500 x 65500 pixels (12 GB decoded).
    let mut jbomb = jpg.clone();
    let sof = jbomb.windows(2).position(|w| w == [0xff, 0xc0]).unwrap();
    jbomb[sof + 5..sof + 7].copy_from_slice(&65_500u16.to_be_bytes());
    jbomb[sof + 7..sof + 9].copy_from_slice(&65_500u16.to_be_bytes());
    write("bomb.jpg", &jbomb);
    let garbage: Vec<u8> = (0..512u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    write("garbage.png", &garbage);
}
