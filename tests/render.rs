//! Re-projection renders: known poses from known angles give the expected silhouettes, near parts
//! cover far ones, the side-by-side panel shows the frame's picture, and a small golden image.

use celcap::render::figure::{Bone, CapsuleColours, CapsuleFigure};
use celcap::render::{render_pose, to_image, OriginalPanel, RenderJob, Style, View};
use celcap::skeleton::{load_skeleton, Skeleton};
use celcap::solve::{FrameObs, OrbitCamera, Viewport};
use glam::{DVec2, DVec3};
use image::RgbaImage;

const W: u32 = 400;
const H: u32 = 400;
const BG: [u8; 3] = [255, 255, 255];
const RED: [u8; 3] = [220, 40, 40];
const BLUE: [u8; 3] = [40, 40, 220];

fn data(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(p)
}

fn skeleton() -> Skeleton {
    Skeleton::from_tree(
        "l",
        &[
            ("a".into(), None, DVec3::ZERO),
            ("b".into(), Some("a".into()), DVec3::new(0.0, 2.0, 0.0)),
            ("c".into(), Some("a".into()), DVec3::new(0.0, 0.0, 1.0)),
        ],
    )
    .unwrap()
}

/// An L: a vertical bone a-b (radius 0.2) and a bone a-c toward the viewer (0.3 tapering to 0.1).
fn figure(second: [u8; 3]) -> CapsuleFigure {
    CapsuleFigure {
        bones: vec![
            Bone {
                parent: 0,
                joint: 1,
                r_parent: 0.2,
                r_joint: 0.2,
                fill: RED,
            },
            Bone {
                parent: 0,
                joint: 2,
                r_parent: 0.3,
                r_joint: 0.1,
                fill: second,
            },
        ],
        balls: vec![],
        colours: CapsuleColours::default(),
    }
}

fn pose() -> Vec<Option<DVec3>> {
    skeleton().rest_positions().into_iter().map(Some).collect()
}

fn flat(outline: f32) -> Style {
    Style {
        background: BG,
        ink: [0, 0, 0],
        outline_px: outline,
        anti_alias: true,
    }
}

const VIEWPORT: Viewport = Viewport {
    pixels_per_unit: 100.0,
    center: DVec2::new(200.0, 260.0),
};

fn render(fig: &CapsuleFigure, yaw: f64, pitch: f64, style: &Style) -> RgbaImage {
    let view = View {
        camera: OrbitCamera::new(yaw, pitch),
        viewport: VIEWPORT,
    };
    to_image(render_pose(fig, &pose(), &view, style, W, H).unwrap())
}

/// Pixels more than half covered (the fills differ from the background by 215 at most), and
/// their bounding box.
fn silhouette(img: &RgbaImage) -> (usize, [u32; 4]) {
    let mut n = 0;
    let mut bb = [u32::MAX, u32::MAX, 0, 0];
    for (x, y, p) in img.enumerate_pixels() {
        let d: i32 = (0..3)
            .map(|c| (p[c] as i32 - BG[c] as i32).abs())
            .max()
            .unwrap();
        if d > 107 {
            n += 1;
            bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
        }
    }
    (n, bb)
}

/// The analytic silhouette: a pixel centre inside the hull of a bone's two discs (a disc whose
/// centre and radius run linearly from one end to the other) of any bone.
fn expected(fig: &CapsuleFigure, camera: OrbitCamera) -> (usize, [u32; 4]) {
    let p = pose();
    let caps: Vec<(DVec2, f64, DVec2, f64)> = fig
        .bones
        .iter()
        .map(|b| {
            let px = |j: usize| VIEWPORT.to_pixel(camera.view(p[j].unwrap()));
            (
                px(b.parent),
                b.r_parent * 100.0,
                px(b.joint),
                b.r_joint * 100.0,
            )
        })
        .collect();
    let inside = |q: DVec2| {
        caps.iter().any(|&(a, ra, b, rb)| {
            (0..=400).any(|i| {
                let t = i as f64 / 400.0;
                q.distance(a.lerp(b, t)) <= ra + (rb - ra) * t
            })
        })
    };
    let mut n = 0;
    let mut bb = [u32::MAX, u32::MAX, 0, 0];
    for y in 0..H {
        for x in 0..W {
            if inside(DVec2::new(x as f64 + 0.5, y as f64 + 0.5)) {
                n += 1;
                bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
            }
        }
    }
    (n, bb)
}

fn close_box(got: [u32; 4], want: [u32; 4], tol: i64) -> bool {
    got.iter()
        .zip(want)
        .all(|(&g, w)| (g as i64 - w as i64).abs() <= tol)
}

#[test]
fn a_known_pose_gives_the_expected_silhouette_from_known_angles() {
    let fig = figure(BLUE);
    // Boxes by hand, in pixels: ppu 100, origin at (200, 260), v down.
    let cases = [
        // Front: the bone toward the viewer is a disc of radius 0.3 at the root.
        (0.0, 0.0, [170, 40, 230, 290]),
        // Side: it points right, 1 unit long, ending in a disc of 0.1.
        (90.0, 0.0, [170, 40, 310, 290]),
        // The other side: it points left.
        (-90.0, 0.0, [90, 40, 230, 290]),
        // From above: the vertical bone is a disc, the other points down the picture.
        (0.0, 90.0, [170, 230, 230, 370]),
    ];
    for (yaw, pitch, by_hand) in cases {
        let img = render(&fig, yaw, pitch, &flat(0.0));
        let (area, bb) = silhouette(&img);
        let (want_area, want_bb) = expected(&fig, OrbitCamera::new(yaw, pitch));
        assert!(
            close_box(want_bb, by_hand, 1),
            "yaw {yaw} pitch {pitch}: model box {want_bb:?}, by hand {by_hand:?}"
        );
        assert!(
            close_box(bb, want_bb, 1),
            "yaw {yaw} pitch {pitch}: box {bb:?}, expected {want_bb:?}"
        );
        let rel = (area as f64 - want_area as f64).abs() / want_area as f64;
        assert!(
            rel < 0.01,
            "yaw {yaw} pitch {pitch}: area {area} px, expected {want_area} px"
        );
    }
    // The front and side areas differ by the second bone's length seen side on.
    let front = silhouette(&render(&fig, 0.0, 0.0, &flat(0.0))).0;
    let side = silhouette(&render(&fig, 90.0, 0.0, &flat(0.0))).0;
    assert!(side as f64 > front as f64 * 1.2, "{front} {side}");
}

#[test]
fn the_ink_outline_is_drawn_around_the_fill() {
    let fig = figure(BLUE);
    let img = render(&fig, 90.0, 0.0, &flat(6.0));
    let (_, bb) = silhouette(&img);
    // Half the outline (3 px) outside the fill on every side.
    assert!(close_box(bb, [167, 37, 313, 293], 1), "{bb:?}");
    // The rim of the vertical bone is ink, its middle is fill.
    assert_eq!(&img.get_pixel(181, 150).0[..3], &[0, 0, 0]);
    assert_eq!(&img.get_pixel(200, 150).0[..3], &RED);
}

#[test]
fn near_parts_cover_far_ones() {
    // From yaw 90 the second bone (toward +z) lies along +x over the root end of the first; from
    // yaw 0 it points at the viewer: it is nearer and covers the vertical bone's root.
    let fig = figure(BLUE);
    let front = render(&fig, 0.0, 0.0, &flat(0.0));
    assert_eq!(&front.get_pixel(200, 258).0[..3], &BLUE);
    // From behind (yaw 180) it points away: the vertical bone is nearer and covers it.
    let back = render(&fig, 180.0, 0.0, &flat(0.0));
    assert_eq!(&back.get_pixel(200, 258).0[..3], &RED);
    // Where only the far bone is, it still shows.
    assert_eq!(&back.get_pixel(200, 285).0[..3], &BLUE);
}

fn rest_human(yaw: f64, pitch: f64, size: u32) -> RgbaImage {
    let skel = load_skeleton("human").unwrap();
    let fig = CapsuleFigure::new(&skel);
    let pose: Vec<Option<DVec3>> = skel.rest_positions().into_iter().map(Some).collect();
    let style = Style::for_size(size, size);
    let cam = OrbitCamera::new(yaw, pitch);
    let view = View::fit(
        &fig,
        &[pose.as_slice()],
        cam,
        DVec2::splat(size as f64),
        4.0,
    );
    to_image(render_pose(&fig, &pose, &view, &style, size, size).unwrap())
}

#[test]
fn golden_image_of_the_human_rest_pose() {
    let img = rest_human(30.0, 10.0, 96);
    let path = data("golden/render_human_yaw30_pitch10.png");
    if std::env::var_os("CELCAP_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        img.save(&path).unwrap();
    }
    let golden = image::open(&path)
        .expect("golden image (CELCAP_BLESS=1 writes it)")
        .to_rgba8();
    assert_eq!(golden.dimensions(), img.dimensions());
    let mut total = 0u64;
    let mut off = 0usize;
    for (a, b) in img.pixels().zip(golden.pixels()) {
        let d = (0..3)
            .map(|c| (a[c] as i32 - b[c] as i32).unsigned_abs())
            .max()
            .unwrap();
        total += d as u64;
        if d > 48 {
            off += 1;
        }
    }
    let n = (img.width() * img.height()) as f64;
    let mean = total as f64 / n;
    assert!(
        mean < 2.0 && (off as f64) < 0.01 * n,
        "differs from the golden image: mean {mean:.2}, {off} pixels off"
    );
}

#[test]
fn the_side_by_side_panel_shows_the_frame_picture_and_falls_back_without_one() {
    let skel = load_skeleton("human").unwrap();
    let fig = CapsuleFigure::new(&skel);
    let pose: Vec<Option<DVec3>> = skel.rest_positions().into_iter().map(Some).collect();
    let size = DVec2::new(128.0, 128.0);
    let view = View::fit(
        &fig,
        &[pose.as_slice()],
        OrbitCamera::new(90.0, 0.0),
        size,
        4.0,
    );
    let orig = View::fit(&fig, &[pose.as_slice()], OrbitCamera::default(), size, 4.0);
    let picture = data("drawings/char1/texture.png");
    let mut clicks = FrameObs::empty(skel.len());
    clicks.points[0] = Some(DVec2::new(254.0, 301.0));
    let job = |images: Vec<Option<std::path::PathBuf>>| RenderJob {
        figure: &fig,
        poses: vec![pose.as_slice(); 3],
        views: vec![view],
        style: Style::for_size(128, 128),
        width: 128,
        height: 128,
        original: Some(OriginalPanel {
            images,
            clicks: vec![clicks.clone(); 3],
            views: vec![orig],
        }),
    };
    let j = job(vec![Some(picture.clone()), None, Some(data("nope.png"))]);
    assert_eq!(j.output_size(), (256, 128));
    let with_picture = j.render(0).unwrap();
    let without = j.render(1).unwrap();
    let expected_picture = image::open(&picture).unwrap().to_rgba8();
    // The right half (the new view) is the same; the left differs: the picture or the pose.
    let half =
        |img: &RgbaImage, x0: u32| image::imageops::crop_imm(img, x0, 0, 128, 128).to_image();
    assert_eq!(half(&with_picture, 128), half(&without, 128));
    assert_ne!(half(&with_picture, 0), half(&without, 0));
    // The picture is fitted into the panel: opaque picture pixels show at their place.
    let s = (128.0 / 508.0f64).min(128.0 / 602.0);
    let ox = (128.0 - 508.0 * s) / 2.0;
    let (mut tried, mut matched) = (0, 0);
    for py in (20..600).step_by(23) {
        for px in (20..500).step_by(23) {
            let want = expected_picture.get_pixel(px, py);
            if want[3] < 255 || (px as f64 - 254.0).hypot(py as f64 - 301.0) < 30.0 {
                continue;
            }
            let got = with_picture.get_pixel((ox + px as f64 * s) as u32, (py as f64 * s) as u32);
            let d: i32 = (0..3)
                .map(|c| (got[c] as i32 - want[c] as i32).abs())
                .max()
                .unwrap();
            tried += 1;
            matched += (d < 40) as usize;
        }
    }
    assert!(
        tried > 50 && matched * 10 > tried * 8,
        "{matched} of {tried}"
    );
    // The click is marked on the picture.
    let mark = with_picture.get_pixel((ox + 254.0 * s) as u32, (301.0 * s) as u32);
    assert!(mark[0] > 200 && mark[1] > 180 && mark[2] < 120, "{mark:?}");
    // A picture that cannot be read is an error naming it.
    let e = j.render(2).unwrap_err();
    assert!(e.to_string().contains("nope.png"), "{e}");
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn framing_a_shot_fixed_or_following_the_root() {
    use celcap::render::Framing;
    let fig = figure(BLUE);
    let here = pose();
    let far: Vec<Option<DVec3>> = here
        .iter()
        .map(|p| p.map(|q| q + DVec3::new(30.0, 0.0, 0.0)))
        .collect();
    let poses = [here.as_slice(), far.as_slice()];
    let cam = OrbitCamera::default();
    let size = DVec2::new(200.0, 200.0);
    let (shot, f) = View::fit_shot(&fig, &poses, cam, size, 10.0, Framing::Shot);
    assert_eq!(f, Framing::Shot);
    assert_eq!(shot[0], shot[1]);
    // 30 units of travel: one fixed view draws the figure tiny, so auto follows.
    let (follow, f) = View::fit_shot(&fig, &poses, cam, size, 10.0, Framing::Auto);
    assert_eq!(f, Framing::Follow);
    let root_px = |v: &View, p: &[Option<DVec3>]| v.viewport.to_pixel(cam.view(p[0].unwrap()));
    assert!((root_px(&follow[0], &here) - root_px(&follow[1], &far)).length() < 1e-9);
    // The figure (2.5 units tall) fills the height less the margins.
    assert!((follow[0].viewport.pixels_per_unit - 180.0 / 2.5).abs() < 1e-9);
    assert!(shot[0].viewport.pixels_per_unit < 10.0);
    // Without travel, auto keeps the fixed view.
    let (still, f) = View::fit_shot(&fig, &[here.as_slice(); 2], cam, size, 10.0, Framing::Auto);
    assert_eq!(f, Framing::Shot);
    assert_eq!(still[0], still[1]);
}

#[test]
fn joints_the_solve_could_not_place_are_left_out_with_their_bones() {
    let fig = figure(BLUE);
    let view = View {
        camera: OrbitCamera::new(90.0, 0.0),
        viewport: VIEWPORT,
    };
    let mut p = pose();
    p[2] = None;
    let img = to_image(render_pose(&fig, &p, &view, &flat(0.0), W, H).unwrap());
    let (_, bb) = silhouette(&img);
    // Only the vertical bone: 0.2 either side, no bone reaching right to x = 310.
    assert!(close_box(bb, [180, 40, 219, 279], 1), "{bb:?}");
    // Nothing placed: an empty picture.
    let img = to_image(render_pose(&fig, &[None, None, None], &view, &flat(0.0), W, H).unwrap());
    assert_eq!(silhouette(&img).0, 0);
}
