//! graspsynth `model`: robot hands from URDF.
//!
//! A [`Hand`] is built once from a URDF (urdf-rs) and an optional hand
//! description naming the palm and the finger tips; it is immutable and
//! `Send + Sync`. Per-thread scratch lives in [`HandData`]; algorithms are
//! functions over `(&Hand, &mut HandData)` that do not allocate.
//!
//! Frames: everything is in the palm frame P unless a name says otherwise
//! (`X_PL` = pose of link L in P). Units: SI (m, kg, rad, s).
//!
//! Collision geometry is kept as plain descriptions ([`GeometryDesc`]) with
//! mesh paths resolved (`package://`, `file://`, relative); the `geometry`
//! crate turns them into parry shapes.

pub mod description;
pub mod error;
pub mod hand;
pub mod ik;
pub mod kinematics;
pub mod load;
pub mod math;
pub mod reach;
pub mod resolve;
#[doc(hidden)]
pub mod testutil;

pub use description::{FingerDesc, HandDesc};
pub use error::ModelError;
pub use hand::{
    CollisionDesc, Finger, GeometryDesc, Hand, Inertial, Joint, JointCoord, JointKind, Link,
};
pub use kinematics::{
    angular_jacobian, com_jacobian, com_position, forward_kinematics, point_jacobian,
    point_position, tip_position, HandData,
};
pub use load::{hand_from_urdf_str, load_hand, LoadOptions};
pub use resolve::PackagePaths;

/// Parse joint assignments `name=value,name=value` (rad or m) into a full q,
/// starting from `base`.
pub fn parse_q_assignments(hand: &Hand, text: &str, base: &[f64]) -> Result<Vec<f64>, ModelError> {
    let mut q = base.to_vec();
    for part in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = |what: String| ModelError::BadAssignment {
            assignment: part.to_string(),
            what,
        };
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| bad("expected name=value".into()))?;
        let i = hand.q_index(name.trim()).ok_or_else(|| {
            bad(format!(
                "no coordinate named '{}' (coordinates: {})",
                name.trim(),
                hand.q_names.join(", ")
            ))
        })?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| bad(format!("'{}' is not a number", value.trim())))?;
        if !v.is_finite() {
            return Err(bad("value must be finite".into()));
        }
        q[i] = v;
    }
    Ok(q)
}
