//! Interference and link-contact detection for a hand configuration against
//! an object (SPEC §4), with parry on the URDF collision geometry.
//!
//! [`HandShapes`] turns each link's collision descriptions into parry shapes
//! once (meshes loaded once, shared); [`HandShapes::check`] runs the
//! per-candidate check with per-thread [`CheckScratch`] and does not allocate
//! in steady state (parry's composite-shape traversal aside).
//!
//! Rules (tolerances in [`CheckTolerances`]):
//! - Links joined by fixed joints form one rigid body; each body makes at most
//!   one contact (SPEC §4, paper assumption 3): its deepest touching point.
//! - Finger body vs object: signed distance `d` of the body's deepest point.
//!   `d > contact`: free. `-contact <= d <= contact`: a link contact at the
//!   touching point, normal = the object's outward surface normal there.
//!   `d < -contact`: interference.
//! - The finger's tip body (the tip link and links fixed to it), when the
//!   finger has a tip contact: its tip ball (centre = the tip point from the
//!   forward kinematics, radius `tip_radius`) may not penetrate any object
//!   piece deeper than `contact` (it touches the object at its contact,
//!   within the IK tolerance). A collision shape of the tip body penetrating
//!   a piece deeper than `contact` is interference unless its deepest point
//!   lies inside the tip ball grown by `contact` (that overlap is the tip
//!   contact itself, and the ball's own check bounds its depth); touching
//!   within `contact` is ignored (no second contact on the body).
//! - Palm group (links on no finger) vs object: penetration deeper than
//!   `contact` is interference; touching is allowed and is not a contact.
//! - Finger vs finger: links of different fingers penetrating deeper than
//!   `contact`. Links of one finger are not checked against each other, nor
//!   fingers against the palm (joints sit on the palm).
//! - Order of checks (first failure reported): joint limits, finger/object,
//!   finger/finger, palm/object.
//!
//! Link meshes are replaced by the convex hull of each of their connected
//! components (conservative for interference); object pieces are convex
//! polyhedra or triangle meshes (see [`crate::object`]). A link shape whose
//! reference point lies inside a closed non-convex object piece without
//! touching its surface is counted as penetrating by its distance to the
//! surface.

use crate::error::GeometryError;
use crate::mesh::{load_mesh, P3, V3};
use crate::object::{ObjectModel, Piece};
use crate::support::HullSupport;
use model::math::{Iso3, Rot3};
use model::{GeometryDesc, Hand, HandData, JointKind};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::query::details::contact_support_map_support_map;
use parry3d_f64::shape::{
    Ball, ConvexPolyhedron, HalfSpace, Shape, SharedShape, SupportMap, TriMesh,
};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

/// One collision shape of a link.
#[allow(non_snake_case)]
#[derive(Clone)]
pub struct LinkShape {
    /// Link index in the hand.
    pub link: usize,
    /// Index of the collision description in `Link::collisions`.
    pub collision: usize,
    /// Pose of the parry shape's frame in the link frame (the URDF geometry
    /// pose, with cylinders/capsules turned from parry's y axis to URDF's z).
    pub X_LS: Iso3,
    /// The parry shape.
    pub shape: SharedShape,
    /// Bounding box in the shape frame (m).
    pub local_aabb: Aabb,
    /// `shape`'s support function, faster and bit for bit parry's, when
    /// `shape` is a convex polyhedron (see [`crate::support`]).
    pub support: Option<Arc<HullSupport>>,
}

impl std::fmt::Debug for LinkShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkShape")
            .field("link", &self.link)
            .field("collision", &self.collision)
            .field("shape", &self.shape.shape_type())
            .finish()
    }
}

/// Parry shapes of every link of a hand, built once; immutable, `Send + Sync`.
#[derive(Debug, Clone)]
pub struct HandShapes {
    /// All shapes, grouped by link in link order.
    pub shapes: Vec<LinkShape>,
    /// `shapes[link_range[l]]` are the shapes of link l.
    pub link_range: Vec<std::ops::Range<usize>>,
    /// Rigid body of each link (links joined by fixed joints share one; the
    /// body id is its root link's index).
    pub body: Vec<usize>,
    /// Finger of each link (`None` = palm group).
    pub finger: Vec<Option<usize>>,
    /// Pairs of shape indices (links of different fingers) checked for finger/finger interference.
    pub finger_pairs: Vec<(u32, u32)>,
    /// Notes from building (mesh repairs, hulls).
    pub warnings: Vec<String>,
}

/// Tolerances of [`HandShapes::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckTolerances {
    /// Joint limit slack (rad or m).
    pub joint_limit: f64,
    /// Contact tolerance (m): signed distance within `±contact` is touching;
    /// deeper penetration is interference.
    pub contact: f64,
}

impl Default for CheckTolerances {
    /// `joint_limit = 1e-9`, `contact = 1e-3 m`.
    fn default() -> Self {
        Self {
            joint_limit: 1e-9,
            contact: 1e-3,
        }
    }
}

/// The expected tip contact of a finger (from the sampled candidate).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipContact {
    /// Contact point on the object surface, in W (m).
    pub p_W: V3,
    /// Outward object normal there, in W.
    pub n_W: V3,
}

/// A contact found on a non-tip link.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkContact {
    /// Finger index.
    pub finger: usize,
    /// Link index (the link whose shape touches).
    pub link: usize,
    /// Contact point on the object surface, in W (m).
    pub p_W: V3,
    /// Outward object normal at the contact, in W (the finger pushes along `-n_W`).
    pub n_W: V3,
    /// The touching point on the link, in the link frame L (m).
    pub p_L: V3,
    /// Signed distance link-object (m): negative = penetration (>= -contact tol).
    pub distance: f64,
}

/// Why a configuration was pruned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PruneReason {
    /// Coordinate `coordinate` of q is outside its limits.
    JointLimit {
        /// Index into q.
        coordinate: usize,
    },
    /// A finger link penetrates the object beyond its contact.
    FingerObject {
        /// Finger index.
        finger: usize,
        /// Link index.
        link: usize,
    },
    /// Links of two fingers interpenetrate.
    FingerFinger {
        /// Link index (lower finger).
        link_a: usize,
        /// Link index (other finger).
        link_b: usize,
    },
    /// A palm-group link penetrates the object.
    PalmObject {
        /// Link index.
        link: usize,
    },
}

/// Category of a [`PruneReason`], for counting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PruneKind {
    /// Joint limits.
    JointLimit = 0,
    /// Finger/object.
    FingerObject = 1,
    /// Finger/finger.
    FingerFinger = 2,
    /// Palm/object.
    PalmObject = 3,
}

impl PruneKind {
    /// All kinds, in check order.
    pub const ALL: [PruneKind; 4] = [
        PruneKind::JointLimit,
        PruneKind::FingerObject,
        PruneKind::FingerFinger,
        PruneKind::PalmObject,
    ];
    /// Short name ("joint limit", "finger/object", ...).
    pub fn name(self) -> &'static str {
        match self {
            PruneKind::JointLimit => "joint limit",
            PruneKind::FingerObject => "finger/object",
            PruneKind::FingerFinger => "finger/finger",
            PruneKind::PalmObject => "palm/object",
        }
    }
}

impl PruneReason {
    /// The category.
    pub fn kind(&self) -> PruneKind {
        match self {
            PruneReason::JointLimit { .. } => PruneKind::JointLimit,
            PruneReason::FingerObject { .. } => PruneKind::FingerObject,
            PruneReason::FingerFinger { .. } => PruneKind::FingerFinger,
            PruneReason::PalmObject { .. } => PruneKind::PalmObject,
        }
    }
}

/// Result of [`HandShapes::check`]: the link contacts (borrowed from the
/// scratch), or why the configuration is pruned.
pub type CheckOutcome<'s> = Result<&'s [LinkContact], PruneReason>;

#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy)]
struct Best {
    dist: f64,
    shape: u32,
    p_O: P3,
    n_O: V3,
    p_S: P3,
}

/// Per-thread scratch for [`HandShapes::check`].
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct CheckScratch {
    X_OS: Vec<Iso3>,
    aabb_O: Vec<Aabb>,
    best: Vec<Option<Best>>,
    contacts: Vec<LinkContact>,
}

impl CheckScratch {
    /// Scratch sized for `shapes`.
    pub fn new(shapes: &HandShapes) -> Self {
        Self {
            X_OS: vec![Iso3::identity(); shapes.shapes.len()],
            aabb_O: vec![Aabb::new_invalid(); shapes.shapes.len()],
            best: vec![None; shapes.body.len()],
            contacts: Vec::with_capacity(shapes.body.len()),
        }
    }
}

/// Centre of a fingertip ball of `radius` (m) touching the surface at `p`
/// with outward normal `n` (unit): `p + radius n`. The IK target of the tip point.
pub fn tip_center(p: &V3, n: &V3, radius: f64) -> V3 {
    p + n * radius
}

/// Distance (m) between finger `finger`'s tip point (from the last FK, palm
/// at `X_WP`) and the centre its tip ball must have to touch `tip`.
#[allow(non_snake_case)]
pub fn tip_error(
    hand: &Hand,
    data: &HandData,
    X_WP: &Iso3,
    finger: usize,
    tip: &TipContact,
) -> f64 {
    let f = &hand.fingers[finger];
    let p_W = X_WP * (data.X_PL[f.tip_link] * P3::from(f.p_LT));
    (p_W.coords - tip_center(&tip.p_W, &tip.n_W, f.tip_radius)).norm()
}

fn hull_pieces(
    path: &std::path::Path,
    scale: V3,
) -> Result<(Vec<SharedShape>, String), GeometryError> {
    let (m, rep) = load_mesh(path, scale)?;
    let comps = m.components();
    let mut out = Vec::with_capacity(comps.len());
    for (ci, c) in comps.iter().enumerate() {
        let sub = m.submesh(c);
        let hull = ConvexPolyhedron::from_convex_hull(&sub.vertices).ok_or_else(|| {
            GeometryError::Shape {
                path: path.to_path_buf(),
                element: format!("component {ci}"),
                message: "convex hull is degenerate (flat or fewer than 4 points)".into(),
            }
        })?;
        out.push(SharedShape::new(hull));
    }
    let note = format!(
        "{}: {} triangles -> convex hull of {} component(s) ({} degenerate, {} duplicate triangles removed)",
        path.display(),
        m.triangles.len(),
        comps.len(),
        rep.degenerate_removed,
        rep.duplicates_removed
    );
    Ok((out, note))
}

impl HandShapes {
    /// Build the parry shapes of every link's collision geometry. Boxes,
    /// spheres, cylinders and capsules (URDF axes: along z, centred) map to
    /// parry primitives (a capsule of radius 0 is a segment); meshes are
    /// loaded once per (file, scale) and replaced by the convex hull of each
    /// connected component.
    pub fn new(hand: &Hand) -> Result<Self, GeometryError> {
        let mut cache: HashMap<(PathBuf, [u64; 3]), Vec<SharedShape>> = HashMap::new();
        let mut shapes = Vec::new();
        let mut link_range = Vec::with_capacity(hand.links.len());
        let mut warnings = Vec::new();
        // parry's cylinders and capsules run along y; URDF's along z.
        let y_to_z = Iso3::from_parts(
            nalgebra::Translation3::identity(),
            Rot3::from_axis_angle(&V3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let bad = |li: usize, ci: usize, m: String| GeometryError::BadValue {
            path: hand.source.clone(),
            element: format!("link '{}' collision {ci}", hand.links[li].name),
            message: m,
        };
        for (li, link) in hand.links.iter().enumerate() {
            let start = shapes.len();
            for (ci, c) in link.collisions.iter().enumerate() {
                let mut push = |x: Iso3, s: SharedShape| {
                    let local_aabb = s.compute_local_aabb();
                    let support = HullSupport::of_shape(&s);
                    shapes.push(LinkShape {
                        link: li,
                        collision: ci,
                        X_LS: x,
                        shape: s,
                        local_aabb,
                        support,
                    });
                };
                let pos = |v: f64| v.is_finite() && v > 0.0;
                match &c.geometry {
                    GeometryDesc::Box { size } => {
                        if !size.iter().all(|&v| pos(v)) {
                            return Err(bad(li, ci, format!("box size {size:?} must be positive")));
                        }
                        push(
                            c.X_LG,
                            SharedShape::cuboid(size.x / 2.0, size.y / 2.0, size.z / 2.0),
                        );
                    }
                    GeometryDesc::Sphere { radius } => {
                        if !pos(*radius) {
                            return Err(bad(
                                li,
                                ci,
                                format!("sphere radius {radius} must be positive"),
                            ));
                        }
                        push(c.X_LG, SharedShape::ball(*radius));
                    }
                    GeometryDesc::Cylinder { radius, length } => {
                        if !(pos(*radius) && pos(*length)) {
                            return Err(bad(
                                li,
                                ci,
                                "cylinder radius and length must be positive".into(),
                            ));
                        }
                        push(
                            c.X_LG * y_to_z,
                            SharedShape::cylinder(length / 2.0, *radius),
                        );
                    }
                    GeometryDesc::Capsule { radius, length } => {
                        if !(radius.is_finite()
                            && *radius >= 0.0
                            && length.is_finite()
                            && *length >= 0.0)
                        {
                            return Err(bad(
                                li,
                                ci,
                                "capsule radius and length must be >= 0".into(),
                            ));
                        }
                        let h = length / 2.0;
                        if *radius == 0.0 {
                            if *length == 0.0 {
                                return Err(bad(
                                    li,
                                    ci,
                                    "capsule of zero radius and length".into(),
                                ));
                            }
                            push(
                                c.X_LG,
                                SharedShape::segment(P3::new(0.0, 0.0, -h), P3::new(0.0, 0.0, h)),
                            );
                        } else {
                            push(c.X_LG, SharedShape::capsule_z(h, *radius));
                        }
                    }
                    GeometryDesc::Mesh { path, scale, .. } => {
                        let key = (
                            path.clone(),
                            [scale.x.to_bits(), scale.y.to_bits(), scale.z.to_bits()],
                        );
                        if !cache.contains_key(&key) {
                            let (v, note) = hull_pieces(path, *scale)?;
                            warnings.push(note);
                            cache.insert(key.clone(), v);
                        }
                        for s in &cache[&key] {
                            push(c.X_LG, s.clone());
                        }
                    }
                }
            }
            link_range.push(start..shapes.len());
        }
        // Rigid bodies: merge links attached by fixed joints (parents first).
        let mut body: Vec<usize> = (0..hand.links.len()).collect();
        for (li, link) in hand.links.iter().enumerate().skip(1) {
            if let (Some(j), Some(p)) = (link.joint, link.parent) {
                if hand.joints[j].kind == JointKind::Fixed {
                    body[li] = body[p];
                }
            }
        }
        let finger: Vec<Option<usize>> = hand.links.iter().map(|l| l.finger).collect();
        let mut finger_pairs = Vec::new();
        for i in 0..shapes.len() {
            for j in i + 1..shapes.len() {
                let (fa, fb) = (finger[shapes[i].link], finger[shapes[j].link]);
                if let (Some(a), Some(b)) = (fa, fb) {
                    if a != b {
                        finger_pairs.push((i as u32, j as u32));
                    }
                }
            }
        }
        Ok(Self {
            shapes,
            link_range,
            body,
            finger,
            finger_pairs,
            warnings,
        })
    }

    /// Every shape's pose `X_OS` and world-aligned box in the object frame,
    /// into `scratch`, for the palm pose `X_WP` and the object pose `X_WO`;
    /// returns the palm's pose in the object frame, `X_OP`.
    #[allow(non_snake_case)]
    fn pose_shapes(
        &self,
        data: &HandData,
        X_WP: &Iso3,
        X_WO: &Iso3,
        scratch: &mut CheckScratch,
    ) -> Iso3 {
        let X_OP = X_WO.inv_mul(X_WP);
        for (k, s) in self.shapes.iter().enumerate() {
            let x = X_OP * data.X_PL[s.link] * s.X_LS;
            scratch.X_OS[k] = x;
            scratch.aabb_O[k] = s.local_aabb.transform_by(&x);
        }
        X_OP
    }

    /// The per-candidate check (SPEC §4) of the hand at the configuration of
    /// the last forward kinematics in `data` (`data.q`), palm at `X_WP`,
    /// object at `X_WO`. `tips[f]` is finger f's expected tip contact (`None`:
    /// the finger has no tip contact, its tip body is treated like any link).
    /// Returns the link contacts found (in `scratch`, at most one per rigid
    /// body, in link order) or the first failed check.
    #[allow(non_snake_case, clippy::too_many_arguments)]
    pub fn check<'s>(
        &self,
        hand: &Hand,
        data: &HandData,
        X_WP: &Iso3,
        object: &ObjectModel,
        X_WO: &Iso3,
        tips: &[Option<TipContact>],
        tol: &CheckTolerances,
        scratch: &'s mut CheckScratch,
    ) -> CheckOutcome<'s> {
        // 1. Joint limits.
        joint_limits(hand, data, tol)?;
        // Shape poses in O.
        let X_OP = self.pose_shapes(data, X_WP, X_WO, scratch);
        scratch.contacts.clear();
        for b in scratch.best.iter_mut() {
            *b = None;
        }
        let obj_box = object.aabb.loosened(tol.contact);
        // 2. Finger bodies vs object: deepest touching point per body; any
        // penetration beyond the tolerance (outside the tip zone) prunes at once.
        for (k, s) in self.shapes.iter().enumerate() {
            let Some(f) = self.finger[s.link] else {
                continue;
            };
            if !scratch.aabb_O[k].intersects(&obj_box) {
                continue;
            }
            let body = self.body[s.link];
            let finger = &hand.fingers[f];
            // Tip ball (centre in O, radius) when this is the finger's tip
            // body with a tip contact.
            let ball = match tips.get(f) {
                Some(Some(_)) if self.body[finger.tip_link] == body => Some((
                    X_OP * (data.X_PL[finger.tip_link] * P3::from(finger.p_LT)),
                    finger.tip_radius,
                )),
                _ => None,
            };
            for piece in &object.pieces {
                if !scratch.aabb_O[k].intersects(&piece.aabb.loosened(tol.contact)) {
                    continue;
                }
                let Some(b) = piece_contact(
                    piece,
                    &scratch.X_OS[k],
                    s.as_support(),
                    tol.contact,
                    k as u32,
                ) else {
                    continue;
                };
                match ball {
                    Some((c_O, r)) => {
                        if b.dist < -tol.contact {
                            let x_O = scratch.X_OS[k] * b.p_S;
                            if (x_O - c_O).norm() > r + tol.contact {
                                return Err(PruneReason::FingerObject {
                                    finger: f,
                                    link: s.link,
                                });
                            }
                        }
                        // Within the ball: the tip contact. Touching elsewhere: ignored.
                    }
                    None => {
                        if b.dist < -tol.contact {
                            return Err(PruneReason::FingerObject {
                                finger: f,
                                link: s.link,
                            });
                        }
                        if scratch.best[body].is_none_or(|o| b.dist < o.dist) {
                            scratch.best[body] = Some(b);
                        }
                    }
                }
            }
        }
        // 2b. Tip balls of fingers with a tip contact vs every object piece.
        for (f, finger) in hand.fingers.iter().enumerate() {
            if !matches!(tips.get(f), Some(Some(_))) || finger.tip_radius <= 0.0 {
                continue;
            }
            let c_O = X_OP * (data.X_PL[finger.tip_link] * P3::from(finger.p_LT));
            let x_ob = Iso3::translation(c_O.x, c_O.y, c_O.z);
            let ball = Ball::new(finger.tip_radius);
            let ball_box = ball.aabb(&x_ob);
            if !ball_box.intersects(&obj_box) {
                continue;
            }
            for piece in &object.pieces {
                if !ball_box.intersects(&piece.aabb.loosened(tol.contact)) {
                    continue;
                }
                if let Some(b) = piece_contact(piece, &x_ob, (&ball, None), tol.contact, 0) {
                    if b.dist < -tol.contact {
                        return Err(PruneReason::FingerObject {
                            finger: f,
                            link: finger.tip_link,
                        });
                    }
                }
            }
        }
        for body in 0..scratch.best.len() {
            let Some(b) = scratch.best[body] else {
                continue;
            };
            let s = &self.shapes[b.shape as usize];
            let f = self.finger[s.link].expect("finger link");
            let p_L = s.X_LS * b.p_S;
            scratch.contacts.push(LinkContact {
                finger: f,
                link: s.link,
                p_W: (X_WO * b.p_O).coords,
                n_W: X_WO.rotation * b.n_O,
                p_L: p_L.coords,
                distance: b.dist,
            });
        }
        // 3. Finger vs finger.
        self.finger_finger(scratch, tol)?;
        // 4. Palm vs object.
        for (k, s) in self.shapes.iter().enumerate() {
            if self.finger[s.link].is_some() || !scratch.aabb_O[k].intersects(&object.aabb) {
                continue;
            }
            for piece in &object.pieces {
                if !scratch.aabb_O[k].intersects(&piece.aabb) {
                    continue;
                }
                if let Some(b) =
                    piece_contact(piece, &scratch.X_OS[k], s.as_support(), 0.0, k as u32)
                {
                    if b.dist < -tol.contact {
                        return Err(PruneReason::PalmObject { link: s.link });
                    }
                }
            }
        }
        Ok(&scratch.contacts)
    }
}

impl HandShapes {
    /// True when no rigid body holds links of two different fingers, the
    /// precondition of [`HandShapes::check_reusing`] (each body's deepest
    /// touching point then comes from one finger's shapes only).
    pub fn finger_bodies_disjoint(&self) -> bool {
        let mut owner: Vec<Option<usize>> = vec![None; self.body.len()];
        for (l, f) in self.finger.iter().enumerate() {
            let Some(f) = *f else { continue };
            let b = self.body[l];
            match owner[b] {
                Some(g) if g != f => return false,
                _ => owner[b] = Some(f),
            }
        }
        true
    }

    /// [`HandShapes::check`] of the whole hand when the per-finger and palm
    /// parts are already known: `finger_contacts[f]` is what `check` of
    /// finger f's shapes alone returned (`Ok`) with this palm pose, object
    /// pose, tip contact `tips[f]`, tolerances and bit-identical link poses
    /// of finger f's links in `data`, and the palm group's own check passed
    /// with bit-identical palm-link poses. Then steps 2, 2b (finger bodies
    /// and tip balls vs the object) and 4 (palm vs object) of the whole-hand
    /// check would repeat those computations operation for operation and
    /// pass, and their link contacts are the per-finger ones merged in body
    /// order (needs [`HandShapes::finger_bodies_disjoint`]); only the joint
    /// limits and the finger/finger step (3) are run. The result equals
    /// `check`'s bit for bit under that precondition, which the caller must
    /// establish (it is not checked here).
    #[allow(non_snake_case, clippy::too_many_arguments)]
    pub fn check_reusing<'s>(
        &self,
        hand: &Hand,
        data: &HandData,
        X_WP: &Iso3,
        X_WO: &Iso3,
        finger_contacts: &[&[LinkContact]],
        tol: &CheckTolerances,
        scratch: &'s mut CheckScratch,
    ) -> CheckOutcome<'s> {
        joint_limits(hand, data, tol)?;
        self.pose_shapes(data, X_WP, X_WO, scratch);
        scratch.contacts.clear();
        for c in finger_contacts {
            scratch.contacts.extend_from_slice(c);
        }
        scratch.contacts.sort_by_key(|c| self.body[c.link]);
        self.finger_finger(scratch, tol)?;
        Ok(&scratch.contacts)
    }

    /// `parry3d_f64::query::contact(x_i, shape i, x_j, shape j,
    /// prediction)` of two of the shapes at poses `x_i`, `x_j` (one frame),
    /// bit for bit, with their [`HullSupport`] where they have one (see
    /// [`pair_contact`]).
    pub fn shape_contact(
        &self,
        i: usize,
        x_i: &Iso3,
        j: usize,
        x_j: &Iso3,
        prediction: f64,
    ) -> Result<Option<parry3d_f64::query::Contact>, parry3d_f64::query::Unsupported> {
        let (a, b) = (self.shapes[i].as_support(), self.shapes[j].as_support());
        pair_contact(x_i, a, x_j, b, prediction)
    }

    /// Step 3 of [`HandShapes::check`] on the shape poses in `scratch`.
    fn finger_finger(
        &self,
        scratch: &CheckScratch,
        tol: &CheckTolerances,
    ) -> Result<(), PruneReason> {
        for &(i, j) in &self.finger_pairs {
            let (i, j) = (i as usize, j as usize);
            if !scratch.aabb_O[i].intersects(&scratch.aabb_O[j]) {
                continue;
            }
            let (si, sj) = (&self.shapes[i], &self.shapes[j]);
            if let Ok(Some(c)) = self.shape_contact(i, &scratch.X_OS[i], j, &scratch.X_OS[j], 0.0) {
                if c.dist < -tol.contact {
                    return Err(PruneReason::FingerFinger {
                        link_a: si.link,
                        link_b: sj.link,
                    });
                }
            }
        }
        Ok(())
    }
}

/// The first coordinate outside its limits (widened by `tol.joint_limit`),
/// as a prune reason.
fn joint_limits(hand: &Hand, data: &HandData, tol: &CheckTolerances) -> Result<(), PruneReason> {
    for (i, (&v, (&lo, &hi))) in data
        .q
        .iter()
        .zip(hand.q_lower.iter().zip(&hand.q_upper))
        .enumerate()
    {
        if !(v >= lo - tol.joint_limit && v <= hi + tol.joint_limit) {
            return Err(PruneReason::JointLimit { coordinate: i });
        }
    }
    Ok(())
}

/// A shape with its [`HullSupport`] when it has one.
type WithSupport<'a> = (&'a dyn Shape, Option<&'a HullSupport>);

impl LinkShape {
    /// The shape and its faster support function.
    fn as_support(&self) -> WithSupport<'_> {
        (&*self.shape, self.support.as_deref())
    }
}

/// The support function parry's dispatcher would use for `shape` on its
/// support-map path, `shape`'s [`HullSupport`] when it has one; `None`
/// for a ball or a half-space (the dispatcher takes other paths for them)
/// and for shapes that are not support maps.
fn support_map<'a>((shape, support): WithSupport<'a>) -> Option<&'a dyn SupportMap> {
    if shape.as_ball().is_some() || shape.as_shape::<HalfSpace>().is_some() {
        return None;
    }
    support
        .map(|h| h as &dyn SupportMap)
        .or(shape.as_support_map())
}

/// `parry3d_f64::query::contact(x1, a, x2, b, prediction)`. When parry's
/// dispatcher would take its support-map path (neither shape a ball nor a
/// half-space, both support maps), that path is called with the shapes'
/// [`HullSupport`] where they have one, which return parry's points bit for
/// bit: the same GJK / EPA operations and the same contact.
fn pair_contact(
    x1: &Iso3,
    a: WithSupport,
    x2: &Iso3,
    b: WithSupport,
    prediction: f64,
) -> Result<Option<parry3d_f64::query::Contact>, parry3d_f64::query::Unsupported> {
    if let (Some(s1), Some(s2)) = (support_map(a), support_map(b)) {
        // As parry's `contact`: pos12 = pos1^-1 pos2, then the contact
        // moved back by (pos1, pos2).
        let pos12 = x1.inv_mul(x2);
        let mut c = contact_support_map_support_map(&pos12, s1, s2, prediction);
        if let Some(c) = &mut c {
            c.transform_by_mut(x1, x2);
        }
        return Ok(c);
    }
    parry3d_f64::query::contact(x1, a.0, x2, b.0, prediction)
}

/// `parry3d_f64::query::contact(X_OS, shape, identity, piece.shape,
/// prediction)`: [`pair_contact`] (the support-map path with the faster
/// support functions), or for a triangle-mesh piece and a shape with a
/// [`HullSupport`] (not a ball) [`trimesh_contact`]; the same contact.
#[allow(non_snake_case)]
fn contact(
    X_OS: &Iso3,
    (shape, support): WithSupport,
    piece: &Piece,
    prediction: f64,
) -> Result<Option<parry3d_f64::query::Contact>, parry3d_f64::query::Unsupported> {
    if let (Some(mesh), Some(hull), None) = (piece.shape.as_trimesh(), support, shape.as_ball()) {
        return Ok(trimesh_contact(X_OS, shape, hull, mesh, prediction));
    }
    let id = Iso3::identity();
    let p = (&*piece.shape, piece.support.as_deref());
    pair_contact(X_OS, (shape, support), &id, p, prediction)
}

/// `parry3d_f64::query::contact(X_OS, shape, identity, mesh, prediction)`
/// for a convex polyhedron `shape` with its [`HullSupport`] `hull` (not a
/// ball) against a triangle mesh, with `hull` as the shape's support
/// function. Operation for operation parry 0.25's path (its dispatcher
/// takes `contact_shape_composite_shape`, then, per triangle of the mesh's
/// BVH whose box meets the shape's box loosened by `prediction`, in the
/// BVH's order, the support-map pair with the triangle first; the first
/// deepest contact is kept, flipped and moved back), and `hull` returns
/// parry's support points bit for bit: the same contact.
#[allow(non_snake_case)]
fn trimesh_contact(
    X_OS: &Iso3,
    shape: &dyn Shape,
    hull: &HullSupport,
    mesh: &TriMesh,
    prediction: f64,
) -> Option<parry3d_f64::query::Contact> {
    let id = Iso3::identity();
    let pos21 = X_OS.inv_mul(&id).inverse();
    let aabb = shape.compute_aabb(&pos21).loosened(prediction);
    let mut best: Option<parry3d_f64::query::Contact> = None;
    for part in mesh.bvh().intersect_aabb(&aabb) {
        let tri = mesh.triangle(part);
        if let Some(c) = contact_support_map_support_map(&pos21, &tri, hull, prediction) {
            if best.is_none_or(|b| c.dist < b.dist) {
                best = Some(c);
            }
        }
    }
    let mut c = best?.flipped();
    c.transform_by_mut(X_OS, &id);
    Some(c)
}

/// Contact (signed distance within `prediction`) of a shape at `X_OS`
/// against one object piece. Points: on the object in O, on the shape in the
/// shape frame.
#[allow(non_snake_case)]
fn piece_contact(
    piece: &Piece,
    X_OS: &Iso3,
    shape: WithSupport,
    prediction: f64,
    k: u32,
) -> Option<Best> {
    match contact(X_OS, shape, piece, prediction) {
        Ok(Some(c)) => Some(Best {
            dist: c.dist,
            shape: k,
            p_O: c.point2,
            n_O: c.normal2.into_inner(),
            p_S: X_OS.inverse_transform_point(&c.point1),
        }),
        _ if !piece.convex && piece.closed => {
            // Entirely inside a non-convex closed piece, away from its surface?
            let p = P3::from(X_OS.translation.vector);
            let proj = piece.shape.project_local_point(&p, false);
            if proj.is_inside {
                let d = proj.point - p;
                let dn = d.norm();
                Some(Best {
                    dist: -dn,
                    shape: k,
                    p_O: proj.point,
                    n_O: if dn > 0.0 { d / dn } else { V3::z() },
                    p_S: P3::origin(),
                })
            } else {
                None
            }
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed, outward-oriented torus about z (radii `big`, `small`, m):
    /// a non-convex triangle mesh.
    fn torus(big: f64, small: f64, nu: u32, nv: u32) -> TriMesh {
        let mut v = Vec::new();
        for i in 0..nu {
            let u = i as f64 * std::f64::consts::TAU / nu as f64;
            for j in 0..nv {
                let w = j as f64 * std::f64::consts::TAU / nv as f64;
                let r = big + small * w.cos();
                v.push(P3::new(r * u.cos(), r * u.sin(), small * w.sin()));
            }
        }
        let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
        let mut t = Vec::new();
        for i in 0..nu {
            for j in 0..nv {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh::with_flags(v, t, parry3d_f64::shape::TriMeshFlags::ORIENTED).unwrap()
    }

    fn bits(c: &parry3d_f64::query::Contact) -> Vec<u64> {
        let mut b = vec![c.dist.to_bits()];
        for v in [c.point1.coords, c.point2.coords, *c.normal1, *c.normal2] {
            b.extend(v.iter().map(|x| x.to_bits()));
        }
        b
    }

    #[test]
    fn pair_contact_equals_parrys_bit_for_bit() {
        // Hulls of 400 (cube-mapped support) and 60 points, a box, a ball,
        // a capsule, a cylinder and a segment, every ordered pair, at
        // poses on a lattice (apart, touching, overlapping), predictions 0
        // and 1 mm: the same contact as parry's `contact`.
        let hull = |n: usize, a: f64| {
            let pts: Vec<P3> = (0..n)
                .map(|k| {
                    let z = 1.0 - (2 * k + 1) as f64 / n as f64;
                    let r = (1.0 - z * z).sqrt();
                    let t = k as f64 * 2.399963229728653;
                    P3::new(a * r * t.cos(), 0.6 * a * r * t.sin(), 2.0 * a * z)
                })
                .collect();
            SharedShape::new(ConvexPolyhedron::from_convex_hull(&pts).unwrap())
        };
        let shapes = [
            hull(400, 0.01),
            hull(60, 0.008),
            SharedShape::cuboid(0.01, 0.004, 0.006),
            SharedShape::ball(0.007),
            SharedShape::capsule_z(0.01, 0.004),
            SharedShape::cylinder(0.01, 0.005),
            SharedShape::segment(P3::new(0.0, 0.0, -0.01), P3::new(0.0, 0.0, 0.01)),
        ];
        let supports: Vec<_> = shapes.iter().map(HullSupport::of_shape).collect();
        let (mut some, mut deep, mut none) = (0, 0, 0);
        for (a, ha) in shapes.iter().zip(&supports) {
            for (b, hb) in shapes.iter().zip(&supports) {
                for ix in -4..=4 {
                    for iy in -2..=2 {
                        for (k, pred) in [0.0, 1e-3].into_iter().enumerate() {
                            let x1 = Iso3::from_parts(
                                nalgebra::Translation3::new(0.001, -0.002, 0.003),
                                Rot3::from_scaled_axis(V3::new(0.2, -0.4 * k as f64, 0.1)),
                            );
                            let x2 = Iso3::from_parts(
                                nalgebra::Translation3::new(
                                    0.006 * ix as f64,
                                    0.007 * iy as f64,
                                    0.002 * (ix + iy) as f64,
                                ),
                                Rot3::from_scaled_axis(V3::new(
                                    0.3 * iy as f64,
                                    0.5,
                                    -0.2 * ix as f64,
                                )),
                            );
                            let want = parry3d_f64::query::contact(&x1, &**a, &x2, &**b, pred);
                            let got = pair_contact(
                                &x1,
                                (&**a, ha.as_deref()),
                                &x2,
                                (&**b, hb.as_deref()),
                                pred,
                            );
                            match (want.unwrap(), got.unwrap()) {
                                (Some(w), Some(g)) => {
                                    assert_eq!(bits(&w), bits(&g), "{x2:?} pred {pred}");
                                    some += 1;
                                    if w.dist < -1e-3 {
                                        deep += 1;
                                    }
                                }
                                (None, None) => none += 1,
                                (w, g) => panic!("{x2:?} pred {pred}: {w:?} vs {g:?}"),
                            }
                        }
                    }
                }
            }
        }
        assert!(
            some > 500 && deep > 200 && none > 200,
            "{some} {deep} {none}"
        );
    }

    #[test]
    fn trimesh_contact_equals_parrys_bit_for_bit() {
        // A 400-point hull (grouped support) and a 60-point one (scanned),
        // at poses on a lattice around a torus (outside, touching within
        // the prediction, penetrating, in the hole), several rotations,
        // predictions 0 and 1 mm: the same contact as parry's `contact`.
        let mesh = torus(0.04, 0.012, 24, 12);
        let shape_tm = SharedShape::new(mesh.clone());
        let hulls: Vec<SharedShape> = [400usize, 60]
            .iter()
            .map(|&n| {
                let pts: Vec<P3> = (0..n)
                    .map(|k| {
                        // Fibonacci points on an ellipsoid (0.01 x 0.006 x 0.02 m).
                        let z = 1.0 - (2 * k + 1) as f64 / n as f64;
                        let r = (1.0 - z * z).sqrt();
                        let a = k as f64 * 2.399963229728653;
                        P3::new(0.01 * r * a.cos(), 0.006 * r * a.sin(), 0.02 * z)
                    })
                    .collect();
                SharedShape::new(ConvexPolyhedron::from_convex_hull(&pts).unwrap())
            })
            .collect();
        let id = Iso3::identity();
        let (mut some, mut deep, mut none) = (0, 0, 0);
        for hull in &hulls {
            let support = HullSupport::of_shape(hull).unwrap();
            for ix in -6..=6 {
                for iy in -2..=2 {
                    for iz in -3..=3 {
                        for (k, pred) in [0.0, 1e-3].into_iter().enumerate() {
                            let rot = Rot3::from_scaled_axis(V3::new(
                                0.3 * ix as f64,
                                0.7 + k as f64,
                                -0.2 * iz as f64,
                            ));
                            let x = Iso3::from_parts(
                                nalgebra::Translation3::new(
                                    0.0095 * ix as f64,
                                    0.011 * iy as f64 + 0.003,
                                    0.0061 * iz as f64,
                                ),
                                rot,
                            );
                            let want =
                                parry3d_f64::query::contact(&x, &**hull, &id, &*shape_tm, pred)
                                    .unwrap();
                            let got = trimesh_contact(&x, &**hull, &support, &mesh, pred);
                            match (&want, &got) {
                                (Some(a), Some(b)) => {
                                    assert_eq!(bits(a), bits(b), "{x:?} pred {pred}");
                                    some += 1;
                                    if a.dist < -1e-3 {
                                        deep += 1;
                                    }
                                }
                                (None, None) => none += 1,
                                _ => panic!("{x:?} pred {pred}: {want:?} vs {got:?}"),
                            }
                        }
                    }
                }
            }
        }
        assert!(
            some > 100 && deep > 20 && none > 100,
            "{some} {deep} {none}"
        );
    }
}
