//! Type aliases and small helpers shared by the model crate.
//!
//! Conventions (SPEC §2): SI units (m, kg, rad, s); frames are named in
//! variable names, e.g. `X_PL` is the pose of link frame L in palm frame P,
//! `p_PC` is point C expressed in P.

/// 3-vector (m, m/s, N, ... depending on use).
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3x3 matrix (rotation, inertia tensor in kg m^2, ...).
pub type Mat3 = nalgebra::Matrix3<f64>;
/// Rigid transform (rotation + translation in m).
pub type Iso3 = nalgebra::Isometry3<f64>;
/// Unit quaternion rotation.
pub type Rot3 = nalgebra::UnitQuaternion<f64>;
/// Dynamically sized matrix.
pub type DMat = nalgebra::DMatrix<f64>;
/// Dynamically sized vector.
pub type DVec = nalgebra::DVector<f64>;

/// URDF pose: translation `xyz` (m) then rotation from roll-pitch-yaw (rad),
/// `R = Rz(yaw) Ry(pitch) Rx(roll)` (the URDF convention, fixed axes x-y-z).
pub fn iso_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Iso3 {
    Iso3::from_parts(
        nalgebra::Translation3::new(xyz[0], xyz[1], xyz[2]),
        Rot3::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
pub fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // Rz(y) Ry(p) Rx(r) built by hand.
        let (r, p, y) = (0.3, -0.7, 1.1);
        let rx = Rot3::from_axis_angle(&Vec3::x_axis(), r);
        let ry = Rot3::from_axis_angle(&Vec3::y_axis(), p);
        let rz = Rot3::from_axis_angle(&Vec3::z_axis(), y);
        let expect = rz * ry * rx;
        let got = iso_from_xyz_rpy([0.0; 3], [r, p, y]).rotation;
        assert!(got.angle_to(&expect) < 1e-12);
    }

    #[test]
    fn skew_is_cross_product() {
        let a = Vec3::new(1.0, -2.0, 0.5);
        let b = Vec3::new(0.3, 0.4, -1.5);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }
}
