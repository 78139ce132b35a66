//! What is drawn for a pose: the seam between a figure model and the rasteriser.
//!
//! A [`Figure`] turns a 3D pose seen by an [`OrbitCamera`] into flat primitives in view units
//! (x right, y up) with a depth (larger is nearer); the rasteriser sorts and draws them. Per-bone
//! capsules ([`CapsuleFigure`]) are the figure today; a bound mesh implements the same trait with
//! [`Shape::Polygon`] faces (one per triangle, its depth the mean of its corners) and the rest of
//! the renderer stays as it is.

use glam::{DVec2, DVec3};

use crate::skeleton::Skeleton;
use crate::solve::OrbitCamera;

/// A colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// A flat 2D shape in view units (x right, y up).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// The convex hull of two discs: what a tapered capsule (two spheres and the cone between
    /// them) looks like from any direction under an orthographic camera.
    Capsule {
        a: DVec2,
        ra: f64,
        b: DVec2,
        rb: f64,
    },
    /// A closed polygon (a mesh face).
    Polygon(Vec<DVec2>),
}

impl Shape {
    /// The bounding box `(min, max)` of the shape.
    pub fn bounds(&self) -> (DVec2, DVec2) {
        match self {
            Shape::Capsule { a, ra, b, rb } => (
                (*a - DVec2::splat(*ra)).min(*b - DVec2::splat(*rb)),
                (*a + DVec2::splat(*ra)).max(*b + DVec2::splat(*rb)),
            ),
            Shape::Polygon(p) => p.iter().fold(
                (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                |(lo, hi), &q| (lo.min(q), hi.max(q)),
            ),
        }
    }
}

/// One thing to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    /// Toward the viewer is larger: drawn later, covering what is behind it.
    pub depth: f64,
    pub fill: Rgb,
    /// Whether it gets the ink outline.
    pub outline: bool,
}

/// A figure model: what to draw for a pose.
pub trait Figure: Sync {
    /// Appends the primitives of `pose` (joints in the solve's camera frame; `None` joints are
    /// left out with what hangs on them) seen through `camera`, in any order.
    fn primitives(&self, pose: &[Option<DVec3>], camera: &OrbitCamera, out: &mut Vec<Primitive>);

    /// The colours the figure uses (for palette-limited outputs such as GIF).
    fn colours(&self) -> Vec<Rgb>;
}

/// The view-frame bounding box of the primitives, or `None` when there are none.
pub fn bounds_of(prims: &[Primitive]) -> Option<(DVec2, DVec2)> {
    let mut it = prims.iter().map(|p| p.shape.bounds());
    let first = it.next()?;
    Some(it.fold(first, |(lo, hi), (a, b)| (lo.min(a), hi.max(b))))
}

/// Which side of the body a bone is on (from the skeleton's left/right pairs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Centre,
    /// The first joint of a mirror pair and everything below it.
    First,
    /// The second joint of a mirror pair and everything below it.
    Second,
}

/// The cel colours of the capsule figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapsuleColours {
    pub centre: Rgb,
    pub first: Rgb,
    pub second: Rgb,
    pub head: Rgb,
}

impl Default for CapsuleColours {
    fn default() -> Self {
        CapsuleColours {
            centre: [0xf0, 0xc0, 0x8a],
            first: [0x74, 0xa8, 0xde],
            second: [0xe8, 0x84, 0x6c],
            head: [0xf6, 0xd7, 0xae],
        }
    }
}

/// One bone's capsule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    pub parent: usize,
    pub joint: usize,
    /// Radius at the parent end, skeleton units.
    pub r_parent: f64,
    /// Radius at the joint end.
    pub r_joint: f64,
    pub fill: Rgb,
}

/// Per-bone tapered capsules: a stick puppet in a cel look.
#[derive(Debug, Clone, PartialEq)]
pub struct CapsuleFigure {
    pub bones: Vec<Bone>,
    /// Joints drawn as a ball of this radius (heads), in addition to the bones.
    pub balls: Vec<(usize, f64, Rgb)>,
    pub colours: CapsuleColours,
}

impl CapsuleFigure {
    /// Capsules sized from the skeleton's rest pose: limbs about a seventh as thick as they are
    /// long (a floor and a ceiling relative to the figure's span keep fingers visible and long
    /// bones slim), tapering toward the ends; bones on the body's centre line (spine, neck) are
    /// thicker; a leaf joint named like a head gets a ball. Bones of no length are left out.
    pub fn new(skeleton: &Skeleton) -> CapsuleFigure {
        let colours = CapsuleColours::default();
        let span = skeleton.rest_span().max(1e-12);
        let base = 0.028 * span;
        let sides = sides(skeleton);
        let mut bones = Vec::new();
        let mut balls = Vec::new();
        for j in skeleton.bones() {
            let p = skeleton.joints[j].parent.expect("a bone has a parent");
            let len = skeleton.bone_length(j);
            if len <= 1e-9 * span {
                continue;
            }
            let name = skeleton.name(j).to_ascii_lowercase();
            let leaf = skeleton.children(j).next().is_none();
            let (r_parent, r_joint, fill) = match sides[j] {
                Side::Centre => {
                    let r = (0.5 * len).clamp(1.8 * base, 2.8 * base);
                    (r, r * 0.9, colours.centre)
                }
                side => {
                    let r = (0.13 * len).clamp(0.45 * base, 1.5 * base);
                    let fill = if side == Side::First {
                        colours.first
                    } else {
                        colours.second
                    };
                    (r, r * 0.75, fill)
                }
            };
            if leaf && name.contains("head") {
                balls.push((j, (0.6 * len).max(3.2 * base), colours.head));
            }
            bones.push(Bone {
                parent: p,
                joint: j,
                r_parent,
                r_joint,
                fill,
            });
        }
        CapsuleFigure {
            bones,
            balls,
            colours,
        }
    }
}

/// The side of every joint: a joint named first (second) in a mirror pair, and everything below
/// it, is on the first (second) side; the rest is on the centre line.
pub fn sides(skeleton: &Skeleton) -> Vec<Side> {
    let mut side = vec![Side::Centre; skeleton.len()];
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            side[j] = side[p];
        }
        for &(a, b) in &skeleton.mirror_pairs {
            if a == j {
                side[j] = Side::First;
            } else if b == j {
                side[j] = Side::Second;
            }
        }
    }
    side
}

impl Figure for CapsuleFigure {
    fn primitives(&self, pose: &[Option<DVec3>], camera: &OrbitCamera, out: &mut Vec<Primitive>) {
        let view = |j: usize| pose.get(j).copied().flatten().map(|p| camera.view(p));
        for b in &self.bones {
            let (Some(qa), Some(qb)) = (view(b.parent), view(b.joint)) else {
                continue;
            };
            if !(qa.is_finite() && qb.is_finite()) {
                continue;
            }
            out.push(Primitive {
                shape: Shape::Capsule {
                    a: qa.truncate(),
                    ra: b.r_parent,
                    b: qb.truncate(),
                    rb: b.r_joint,
                },
                depth: 0.5 * (qa.z + qb.z),
                fill: b.fill,
                outline: true,
            });
        }
        for &(j, r, fill) in &self.balls {
            let Some(q) = view(j).filter(|q| q.is_finite()) else {
                continue;
            };
            out.push(Primitive {
                shape: Shape::Capsule {
                    a: q.truncate(),
                    ra: r,
                    b: q.truncate(),
                    rb: r,
                },
                // A ball's nearest point: a head sits in front of the neck it hangs on.
                depth: q.z + r,
                fill,
                outline: true,
            });
        }
    }

    fn colours(&self) -> Vec<Rgb> {
        let c = self.colours;
        vec![c.centre, c.first, c.second, c.head]
    }
}
