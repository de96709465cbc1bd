//! The immutable hand model: links, joints, finger chains, collision
//! descriptions. Built once from a URDF (see [`crate::load`]), `Send + Sync`.

use crate::math::{Iso3, Mat3, Vec3};
use std::ops::Range;
use std::path::PathBuf;

/// Collision (or visual) shape as written in the URDF, with mesh paths
/// resolved to files on disk. Sizes in m. No geometry library is involved:
/// the `geometry` crate turns these into parry shapes.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryDesc {
    /// Box with full edge lengths `size` (m), centred on its frame.
    Box {
        /// Full edge lengths along x, y, z (m).
        size: Vec3,
    },
    /// Cylinder along the frame's z axis, centred on its frame.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length along z (m).
        length: f64,
    },
    /// Sphere centred on its frame.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Capsule along z: a segment of `length` (m) swept by a ball of `radius`.
    /// Radius 0 is a line segment (used for the zero-thickness links of R1).
    Capsule {
        /// Radius (m), >= 0.
        radius: f64,
        /// Length of the inner segment along z (m).
        length: f64,
    },
    /// Triangle mesh file (STL, OBJ, DAE...), scaled per axis.
    Mesh {
        /// Resolved path of the mesh file.
        path: PathBuf,
        /// URI exactly as written in the URDF.
        uri: String,
        /// Per-axis scale (dimensionless).
        scale: Vec3,
    },
}

/// One collision element of a link.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionDesc {
    /// Pose of the geometry frame G in the link frame L.
    pub X_LG: Iso3,
    /// The shape.
    pub geometry: GeometryDesc,
}

/// Mass properties of a link.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Mass (kg), >= 0. Zero for a link without an inertial.
    pub mass: f64,
    /// Centre of mass C in the link frame L (m).
    pub p_LC: Vec3,
    /// Rotational inertia about C, expressed in the link frame L (kg m^2).
    pub I_C: Mat3,
}

impl Inertial {
    /// A massless inertial.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            p_LC: Vec3::zeros(),
            I_C: Mat3::zeros(),
        }
    }
}

/// A link of the hand.
#[derive(Debug, Clone)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// Parent link index (`None` for the palm, index 0). Always `< ` own index.
    pub parent: Option<usize>,
    /// Index of the joint connecting the parent to this link (`None` for the palm).
    pub joint: Option<usize>,
    /// Mass properties (zero mass when the URDF gives none).
    pub inertial: Inertial,
    /// Whether the URDF gave an inertial for this link.
    pub has_inertial: bool,
    /// Collision geometry, in the link frame.
    pub collisions: Vec<CollisionDesc>,
    /// Finger whose chain contains this link; `None` for the palm group
    /// (the palm and links rigidly or lockedly attached to it outside fingers).
    pub finger: Option<usize>,
}

/// Joint type (URDF types supported by graspsynth).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis with limits (rad).
    Revolute,
    /// Rotation about the axis without limits (rad).
    Continuous,
    /// Translation along the axis (m).
    Prismatic,
    /// Rigid connection.
    Fixed,
}

/// How a joint's position is obtained from the hand's coordinates q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointCoord {
    /// A fixed joint: no motion.
    Fixed,
    /// An independent coordinate: joint position = `q[index]`.
    Independent {
        /// Index into q.
        index: usize,
    },
    /// A URDF `mimic` joint: position = `multiplier * q[index] + offset`.
    Mimic {
        /// Index into q of the (ultimate) master coordinate.
        index: usize,
        /// Multiplier (dimensionless, or m/rad for mixed types).
        multiplier: f64,
        /// Offset (rad or m).
        offset: f64,
    },
    /// A moving joint that is not on any finger chain: held at `value`.
    Locked {
        /// Position held (rad or m).
        value: f64,
    },
}

/// A joint of the hand.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index (child link frame = joint frame).
    pub child: usize,
    /// Pose of the joint frame J (at zero position) in the parent link frame P.
    pub X_PJ: Iso3,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Lower position limit (rad or m; `-inf` for continuous).
    pub lower: f64,
    /// Upper position limit (rad or m; `+inf` for continuous).
    pub upper: f64,
    /// Effort limit from the URDF (N m or N; 0 when not given).
    pub effort: f64,
    /// How the position follows from q.
    pub coord: JointCoord,
}

impl Joint {
    /// Whether the joint can move (not fixed, not locked).
    pub fn is_moving(&self) -> bool {
        matches!(
            self.coord,
            JointCoord::Independent { .. } | JointCoord::Mimic { .. }
        )
    }

    /// Joint position (rad or m) for hand coordinates `q`.
    pub fn position(&self, q: &[f64]) -> f64 {
        match self.coord {
            JointCoord::Fixed => 0.0,
            JointCoord::Independent { index } => q[index],
            JointCoord::Mimic {
                index,
                multiplier,
                offset,
            } => multiplier * q[index] + offset,
            JointCoord::Locked { value } => value,
        }
    }

    /// `(index into q, d position / d q[index])` for a moving joint.
    pub fn coupling(&self) -> Option<(usize, f64)> {
        match self.coord {
            JointCoord::Independent { index } => Some((index, 1.0)),
            JointCoord::Mimic {
                index, multiplier, ..
            } => Some((index, multiplier)),
            _ => None,
        }
    }
}

/// A finger: the chain from the palm to a tip link.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct Finger {
    /// Name (from the hand description, or the tip link name by default).
    pub name: String,
    /// Tip link index.
    pub tip_link: usize,
    /// Tip point T in the tip link frame (m): where the fingertip touches.
    pub p_LT: Vec3,
    /// Fingertip radius (m): the tip is a ball of this radius around `p_LT`.
    pub tip_radius: f64,
    /// Links of the chain, from the first link after the palm group to the
    /// tip, in order (parents first).
    pub links: Vec<usize>,
    /// Joints of the chain (all types), in order from the palm.
    pub joints: Vec<usize>,
    /// Range of q indices of this finger's independent coordinates.
    pub q_range: Range<usize>,
}

/// The immutable hand model. Coordinates q are ordered finger by finger
/// (each finger's independent joints from palm to tip), so the stacked
/// fingertip Jacobian is block-diagonal unless a mimic joint couples fingers.
#[derive(Debug, Clone)]
pub struct Hand {
    /// Robot name from the URDF.
    pub name: String,
    /// URDF file it was loaded from.
    pub source: PathBuf,
    /// Links in topological order (`links[0]` is the palm; parents first).
    pub links: Vec<Link>,
    /// Joints of the palm's subtree, indexed as in [`Link::joint`].
    pub joints: Vec<Joint>,
    /// Fingers.
    pub fingers: Vec<Finger>,
    /// Name of the joint behind each coordinate of q.
    pub q_names: Vec<String>,
    /// Lower limit of each coordinate (rad or m).
    pub q_lower: Vec<f64>,
    /// Upper limit of each coordinate (rad or m).
    pub q_upper: Vec<f64>,
    /// Joint index behind each coordinate of q.
    pub q_joint: Vec<usize>,
    /// Things said once at load time (massless links, locked joints, missing
    /// visual meshes...).
    pub warnings: Vec<String>,
}

impl Hand {
    /// Number of coordinates M.
    pub fn nq(&self) -> usize {
        self.q_names.len()
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of a coordinate by its joint name.
    pub fn q_index(&self, joint_name: &str) -> Option<usize> {
        self.q_names.iter().position(|n| n == joint_name)
    }

    /// Index of a finger by name.
    pub fn finger_index(&self, name: &str) -> Option<usize> {
        self.fingers.iter().position(|f| f.name == name)
    }

    /// Parent link index array (`parents[0] = None`, `parents[i] < i`).
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.links.iter().map(|l| l.parent).collect()
    }

    /// Total mass of the moving links (kg).
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.inertial.mass).sum()
    }

    /// Whether link `a` is `b` or an ancestor of `b`.
    pub fn is_ancestor_or_self(&self, a: usize, b: usize) -> bool {
        let mut k = Some(b);
        while let Some(i) = k {
            if i == a {
                return true;
            }
            if i < a {
                return false;
            }
            k = self.links[i].parent;
        }
        false
    }

    /// A mid-range configuration (midpoint of finite limits, 0 otherwise).
    pub fn q_mid(&self) -> Vec<f64> {
        self.q_lower
            .iter()
            .zip(&self.q_upper)
            .map(|(&lo, &hi)| {
                if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else if lo.is_finite() && lo > 0.0 {
                    lo
                } else if hi.is_finite() && hi < 0.0 {
                    hi
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Whether `q` is within the joint limits up to `tol` (rad or m).
    pub fn within_limits(&self, q: &[f64], tol: f64) -> bool {
        q.iter()
            .zip(self.q_lower.iter().zip(&self.q_upper))
            .all(|(&v, (&lo, &hi))| v >= lo - tol && v <= hi + tol)
    }

    /// True when the hand moves in the palm's xy plane: every moving revolute
    /// axis is parallel to the palm z axis and every prismatic axis is
    /// perpendicular to it (checked at the zero configuration; this property
    /// is then preserved for all q). Such a hand can be used in planar mode
    /// (x, y, theta_z).
    pub fn is_planar(&self) -> bool {
        // Orientation of each joint frame in the palm at q = 0 with the
        // rotations of moving joints applied do not matter: once every
        // revolute axis is along z, rotations about z keep it so.
        let mut r_pl: Vec<crate::math::Rot3> =
            vec![crate::math::Rot3::identity(); self.links.len()];
        for (i, link) in self.links.iter().enumerate().skip(1) {
            let j = &self.joints[link.joint.expect("non-palm link has a joint")];
            let parent = link.parent.expect("non-palm link has a parent");
            let r = r_pl[parent] * j.X_PJ.rotation;
            let mut rl = r;
            if let JointCoord::Locked { value } = j.coord {
                if matches!(j.kind, JointKind::Revolute | JointKind::Continuous) {
                    rl = r * crate::math::Rot3::from_scaled_axis(j.axis * value);
                }
            }
            if j.is_moving() {
                let a = r * j.axis;
                let ok = match j.kind {
                    JointKind::Revolute | JointKind::Continuous => {
                        a.x.abs() < 1e-9 && a.y.abs() < 1e-9
                    }
                    JointKind::Prismatic => a.z.abs() < 1e-9,
                    JointKind::Fixed => true,
                };
                if !ok {
                    return false;
                }
            }
            r_pl[i] = rl;
        }
        true
    }
}
