//! BVH text from a skeleton and a motion. bvh_anim cannot build a file from code, so the text is
//! written here; the tests read every export back with bvh_anim.
//!
//! - Hierarchy: every skeleton joint is a ROOT/JOINT with its rest offset; a joint without
//!   children gets an End Site a third of its bone long, along the bone (so viewers draw it).
//! - Channels: the root `Xposition Yposition Zposition Zrotation Xrotation Yrotation`, every other
//!   joint `Zrotation Xrotation Yrotation` (local rotation = Rz * Rx * Ry, degrees).
//! - Euler angles are unwrapped frame to frame (no 360-degree jumps), choosing between the two
//!   equivalent triples the one nearer the previous frame.

use glam::{DQuat, DVec3};

use super::motion::Motion;
use crate::skeleton::Skeleton;

/// BVH joint names: no whitespace (it separates tokens), unique, never empty.
pub fn bvh_names(skeleton: &Skeleton) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(skeleton.len());
    for j in &skeleton.joints {
        let mut base: String = j
            .name
            .chars()
            .map(|c| {
                if c.is_whitespace() || c == '{' || c == '}' {
                    '_'
                } else {
                    c
                }
            })
            .collect();
        if base.is_empty() {
            base = "joint".into();
        }
        let mut name = base.clone();
        let mut k = 2;
        while out.contains(&name) {
            name = format!("{base}_{k}");
            k += 1;
        }
        out.push(name);
    }
    out
}

/// Appends `x` with 6 decimals (no exponent).
pub fn push_fixed(out: &mut String, x: f64) {
    let mut b = Vec::with_capacity(24);
    push_fixed_bytes(&mut b, x);
    out.push_str(std::str::from_utf8(&b).unwrap_or("0"));
}

/// As [`push_fixed`], into bytes, fast: the benchmark writes millions of numbers.
pub fn push_fixed_bytes(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        out.extend_from_slice(b"0.000000");
        return;
    }
    let scaled = x * 1e6;
    if scaled.abs() >= 9.0e15 {
        out.extend_from_slice(format!("{x:.6}").as_bytes());
        return;
    }
    // Round half away from zero without a libm call.
    let mut v = if scaled < 0.0 {
        -((-scaled + 0.5) as i64)
    } else {
        (scaled + 0.5) as i64
    };
    if v < 0 {
        out.push(b'-');
        v = -v;
    }
    let (int, frac) = (v / 1_000_000, v % 1_000_000);
    let mut buf = [0u8; 24];
    let mut i = buf.len();
    let mut f = frac;
    for _ in 0..6 {
        i -= 1;
        buf[i] = b'0' + (f % 10) as u8;
        f /= 10;
    }
    i -= 1;
    buf[i] = b'.';
    let mut n = int;
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

fn push_vec(out: &mut String, v: DVec3) {
    push_fixed(out, v.x);
    out.push(' ');
    push_fixed(out, v.y);
    out.push(' ');
    push_fixed(out, v.z);
}

fn wrap_near(a: f64, reference: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - ((a - reference) / tau).round() * tau
}

/// (z, x, y) with q = Rz(z) * Rx(x) * Ry(y), straight from the rotation matrix's entries:
/// R21 = sin x, R01 = -sin z cos x, R11 = cos z cos x, R20 = -cos x sin y, R22 = cos x cos y.
fn zxy_angles(q: DQuat) -> (f64, f64, f64) {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let r21 = 2.0 * (y * z + w * x);
    let r01 = 2.0 * (x * y - w * z);
    let r11 = 1.0 - 2.0 * (x * x + z * z);
    let r20 = 2.0 * (x * z - w * y);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    let ax = r21.clamp(-1.0, 1.0).asin();
    if r21.abs() < 1.0 - 1e-12 {
        (f64::atan2(-r01, r11), ax, f64::atan2(-r20, r22))
    } else {
        // Gimbal lock (x = +-90 degrees): only z + y or z - y is fixed; put it all in z.
        let r10 = 2.0 * (x * y + w * z);
        let r00 = 1.0 - 2.0 * (y * y + z * z);
        (f64::atan2(r10, r00), ax, 0.0)
    }
}

/// Euler angles (z, x, y) in radians of `q` = Rz * Rx * Ry, nearest to `prev`.
pub fn euler_zxy_near(q: DQuat, prev: [f64; 3]) -> [f64; 3] {
    use std::f64::consts::PI;
    let (z, x, y) = zxy_angles(q);
    let a = [
        wrap_near(z, prev[0]),
        wrap_near(x, prev[1]),
        wrap_near(y, prev[2]),
    ];
    let b = [
        wrap_near(z + PI, prev[0]),
        wrap_near(PI - x, prev[1]),
        wrap_near(y + PI, prev[2]),
    ];
    let dist = |e: &[f64; 3]| {
        (0..3)
            .map(|i| (e[i] - prev[i]) * (e[i] - prev[i]))
            .sum::<f64>()
    };
    if dist(&b) < dist(&a) {
        b
    } else {
        a
    }
}

/// The BVH text of a motion. `frame_time` in seconds.
pub fn write_bvh(skeleton: &Skeleton, motion: &Motion, frame_time: f64) -> String {
    write_bvh_with_progress(skeleton, motion, frame_time, &mut |_| {})
}

/// As [`write_bvh`], calling `progress(frames_written)` every few hundred frames.
pub fn write_bvh_with_progress(
    skeleton: &Skeleton,
    motion: &Motion,
    frame_time: f64,
    progress: &mut dyn FnMut(usize),
) -> String {
    let n = skeleton.len();
    let names = bvh_names(skeleton);
    let mut out = String::with_capacity(4096 + motion.frames() * (n * 33 + 40));
    out.push_str("HIERARCHY\n");
    // Depth-first: (joint, depth, closing?)
    let span = skeleton.rest_span().max(1e-6);
    write_joint(skeleton, &names, span, 0, 0, &mut out);
    out.push_str("MOTION\n");
    out.push_str(&format!("Frames: {}\n", motion.frames()));
    let ft = if frame_time.is_finite() && frame_time > 0.0 {
        frame_time
    } else {
        1.0 / 24.0
    };
    out.push_str(&format!("Frame Time: {ft:.7}\n"));
    let order = skeleton.depth_first_order();
    let mut prev = vec![[0.0f64; 3]; n];
    let mut rows = out.into_bytes();
    for f in 0..motion.frames() {
        let rot = motion.rotations(f);
        let r = motion.root[f];
        push_fixed_bytes(&mut rows, r.x);
        rows.push(b' ');
        push_fixed_bytes(&mut rows, r.y);
        rows.push(b' ');
        push_fixed_bytes(&mut rows, r.z);
        for &j in &order {
            let e = euler_zxy_near(rot[j], prev[j]);
            prev[j] = e;
            for a in e {
                rows.push(b' ');
                push_fixed_bytes(&mut rows, a.to_degrees());
            }
        }
        rows.push(b'\n');
        if f % 256 == 255 {
            progress(f + 1);
        }
    }
    progress(motion.frames());
    // Only ASCII was appended to valid UTF-8.
    String::from_utf8(rows).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

fn write_joint(
    skeleton: &Skeleton,
    names: &[String],
    span: f64,
    j: usize,
    depth: usize,
    out: &mut String,
) {
    let ind = "\t".repeat(depth);
    let joint = &skeleton.joints[j];
    if joint.parent.is_none() {
        out.push_str(&format!("{ind}ROOT {}\n{ind}{{\n", names[j]));
    } else {
        out.push_str(&format!("{ind}JOINT {}\n{ind}{{\n", names[j]));
    }
    out.push_str(&format!("{ind}\tOFFSET "));
    push_vec(out, joint.offset);
    out.push('\n');
    if joint.parent.is_none() {
        out.push_str(&format!(
            "{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        ));
    } else {
        out.push_str(&format!(
            "{ind}\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    let kids: Vec<usize> = skeleton.children(j).collect();
    for &c in &kids {
        write_joint(skeleton, names, span, c, depth + 1, out);
    }
    if kids.is_empty() {
        let bone = joint.offset;
        let tip = if bone.length() > 1e-9 * span {
            bone / 3.0
        } else {
            DVec3::new(0.0, 0.05 * span, 0.0)
        };
        out.push_str(&format!("{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET "));
        push_vec(out, tip);
        out.push_str(&format!("\n{ind}\t}}\n"));
    }
    out.push_str(&format!("{ind}}}\n"));
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::EulerRot;

    #[test]
    fn fixed_point_formatting() {
        let mut s = String::new();
        for x in [0.0, -0.0000004, 1.5, -12.25, 123456.0000005, 1e-7, -3.0] {
            s.clear();
            push_fixed(&mut s, x);
            let back: f64 = s.parse().unwrap();
            assert!((back - x).abs() <= 5.1e-7, "{x} -> {s}");
            assert!(!s.contains('e'), "{s}");
        }
    }

    #[test]
    fn direct_euler_matches_glam() {
        let mut k = 0.0f64;
        for _ in 0..200 {
            k += 1.0;
            let (a, b, c) = (
                (k * 0.37).sin() * 3.0,
                (k * 0.91).sin() * 1.5,
                (k * 1.7).cos() * 3.1,
            );
            let q = DQuat::from_euler(EulerRot::ZXY, a, b, c);
            let (z, x, y) = zxy_angles(q);
            let back = DQuat::from_euler(EulerRot::ZXY, z, x, y);
            assert!(back.dot(q).abs() > 1.0 - 1e-12, "{a} {b} {c}");
        }
        // Gimbal lock.
        let q = DQuat::from_euler(EulerRot::ZXY, 0.3, std::f64::consts::FRAC_PI_2, 0.2);
        let (z, x, y) = zxy_angles(q);
        assert!(DQuat::from_euler(EulerRot::ZXY, z, x, y).dot(q).abs() > 1.0 - 1e-9);
    }

    #[test]
    fn euler_roundtrip_and_continuity() {
        let q = DQuat::from_euler(EulerRot::ZXY, 3.0, 0.4, -3.1);
        let e = euler_zxy_near(q, [3.0, 0.4, -3.1]);
        assert!(
            (e[0] - 3.0).abs() < 1e-9 && (e[2] + 3.1).abs() < 1e-9,
            "{e:?}"
        );
        let back = DQuat::from_euler(EulerRot::ZXY, e[0], e[1], e[2]);
        assert!(back.dot(q).abs() > 1.0 - 1e-12);
        // Past +pi it keeps going instead of jumping to -pi.
        let q2 = DQuat::from_euler(EulerRot::ZXY, 3.3, 0.4, -3.1);
        let e2 = euler_zxy_near(q2, e);
        assert!((e2[0] - 3.3).abs() < 1e-9, "{e2:?}");
    }

    #[test]
    fn names_are_tokens() {
        let s = Skeleton::from_tree(
            "t",
            &[
                ("my root".to_string(), None, DVec3::ZERO),
                ("my_root".to_string(), Some("my root".into()), DVec3::Y),
            ],
        )
        .unwrap();
        assert_eq!(bvh_names(&s), vec!["my_root", "my_root_2"]);
    }
}
