//! Seeded synthetic Subproblem 2 instances for the tests and benchmarks of
//! the `sub2` and `search` crates (test support, not public API: included
//! with `#[path]` by the tests and benches that use it).
//!
//! The planar generator uses real 2-link finger kinematics and dynamics
//! (uniform rods, R1-like sizes: links 0.05 m, 0.025 kg; object 4 N) with
//! fingertips on a circle of radius 0.03 m around the object's centre of
//! mass, so the numbers have realistic scales; geometric consistency beyond
//! that (interference, contacts staying on the object across poses) is not
//! modelled.

#![allow(dead_code)]

use std::f64::consts::PI;
use sub2::math::{DMat, DVec};
use sub2::{
    grasp_matrix_planar, grasp_matrix_spatial, object_inertia_planar, ConeKind, FingerStructure,
    PyramidPlacement, Sub2Instance,
};

/// The seeded generator of the workspace (geometry's sampler uses the same).
pub use geometry::sample::SplitMix64;

/// A planar 2-link revolute finger made of uniform rods.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarFinger {
    /// Position of joint 1 in W (m).
    pub base: [f64; 2],
    /// Link lengths (m).
    pub len: [f64; 2],
    /// Link masses (kg).
    pub mass: [f64; 2],
}

impl PlanarFinger {
    /// R1-like finger (0.05 m, 0.025 kg links) at `base`.
    pub fn r1(base: [f64; 2]) -> Self {
        PlanarFinger {
            base,
            len: [0.05, 0.05],
            mass: [0.025, 0.025],
        }
    }

    /// Tip position offset from the base (m) at joint angles `q` (rad).
    pub fn tip_offset(&self, q: [f64; 2]) -> [f64; 2] {
        let [l1, l2] = self.len;
        [
            l1 * q[0].cos() + l2 * (q[0] + q[1]).cos(),
            l1 * q[0].sin() + l2 * (q[0] + q[1]).sin(),
        ]
    }

    /// Position (m) of the point at distance `s` along link `link` (0 or 1).
    pub fn point(&self, q: [f64; 2], link: usize, s: f64) -> [f64; 2] {
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        if link == 0 {
            [self.base[0] + s * c1, self.base[1] + s * s1]
        } else {
            let l1 = self.len[0];
            [
                self.base[0] + l1 * c1 + s * c12,
                self.base[1] + l1 * s1 + s * s12,
            ]
        }
    }

    /// Jacobian (2 x 2, m/rad) of the point at distance `s` along `link`.
    pub fn jacobian(&self, q: [f64; 2], link: usize, s: f64) -> [[f64; 2]; 2] {
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        if link == 0 {
            [[-s * s1, 0.0], [s * c1, 0.0]]
        } else {
            let l1 = self.len[0];
            [[-l1 * s1 - s * s12, -s * s12], [l1 * c1 + s * c12, s * c12]]
        }
    }

    /// Joint-space inertia (2 x 2, kg m^2).
    pub fn mass_matrix(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let [l1, l2] = self.len;
        let [m1, m2] = self.mass;
        let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
        let (i1, i2) = (m1 * l1 * l1 / 12.0, m2 * l2 * l2 / 12.0);
        let c2 = q[1].cos();
        let m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
        let m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
        let m22 = i2 + m2 * lc2 * lc2;
        [[m11, m12], [m12, m22]]
    }

    /// Gravity torque `g_r = -sum_l m_l J_com,l^T g` (N m) for gravity `g`
    /// (m/s^2).
    pub fn gravity_torque(&self, q: [f64; 2], g: [f64; 2]) -> [f64; 2] {
        let mut tau = [0.0; 2];
        for link in 0..2 {
            let jc = self.jacobian(q, link, self.len[link] / 2.0);
            for (k, t) in tau.iter_mut().enumerate() {
                *t -= self.mass[link] * (jc[0][k] * g[0] + jc[1][k] * g[1]);
            }
        }
        tau
    }
}

/// One contact of a [`PlanarGrasp`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarContact {
    /// Finger index.
    pub finger: usize,
    /// Link index (0 or 1).
    pub link: usize,
    /// Distance along the link (m).
    pub s: f64,
    /// Inward normal.
    pub normal: [f64; 2],
}

/// A planar multi-finger grasp of an R1-like object.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarGrasp {
    /// Fingers.
    pub fingers: Vec<PlanarFinger>,
    /// Joint angles per finger (rad).
    pub q: Vec<[f64; 2]>,
    /// Contacts, grouped by finger.
    pub contacts: Vec<PlanarContact>,
    /// Object centre of mass (m).
    pub com: [f64; 2],
    /// Object mass (kg).
    pub mass: f64,
    /// Object inertia about the COM (kg m^2).
    pub izz: f64,
    /// Friction coefficient of all contacts.
    pub mu: f64,
}

impl PlanarGrasp {
    /// The Subproblem 2 matrices (with per-finger structure).
    pub fn instance(&self) -> Sub2Instance {
        let nf = self.fingers.len();
        let m = 2 * nf;
        let l = self.contacts.len();
        let mut m_r = DMat::zeros(m, m);
        for (f, finger) in self.fingers.iter().enumerate() {
            let mm = finger.mass_matrix(self.q[f]);
            for a in 0..2 {
                for b in 0..2 {
                    m_r[(2 * f + a, 2 * f + b)] = mm[a][b];
                }
            }
        }
        let mut j = DMat::zeros(2 * l, m);
        let mut pts = Vec::with_capacity(l);
        for (c, ct) in self.contacts.iter().enumerate() {
            let fi = &self.fingers[ct.finger];
            let q = self.q[ct.finger];
            let jc = fi.jacobian(q, ct.link, ct.s);
            for a in 0..2 {
                for b in 0..2 {
                    j[(2 * c + a, 2 * ct.finger + b)] = jc[a][b];
                }
            }
            pts.push(fi.point(q, ct.link, ct.s));
        }
        Sub2Instance {
            m_r,
            j,
            g: grasp_matrix_planar(&pts, self.com),
            m_b: object_inertia_planar(self.mass, self.izz),
            normals: self
                .contacts
                .iter()
                .map(|c| DVec::from_column_slice(&c.normal))
                .collect(),
            mu: vec![self.mu; l],
            cone: ConeKind::Exact,
            fingers: Some(FingerStructure {
                joints: vec![2; nf],
                contact_finger: self.contacts.iter().map(|c| c.finger).collect(),
            }),
        }
    }

    /// Finger gravity torque (N m) for gravity `g` (m/s^2).
    pub fn gravity_torque(&self, g: [f64; 2]) -> DVec {
        let mut v = DVec::zeros(2 * self.fingers.len());
        for (f, fi) in self.fingers.iter().enumerate() {
            let t = fi.gravity_torque(self.q[f], g);
            v[2 * f] = t[0];
            v[2 * f + 1] = t[1];
        }
        v
    }
}

/// R1 object: 4 N, 0.05 x 0.1 m rectangle.
fn r1_object() -> (f64, f64) {
    let mass = 4.0 / 9.81;
    (mass, mass * (0.05f64.powi(2) + 0.1f64.powi(2)) / 12.0)
}

/// A random two-finger planar grasp: fingertips on roughly opposite sides of
/// a circle of radius 0.03 m around the COM (inward normals, mu = 0.5); with
/// `contacts_per_finger = 2` each finger also touches with link 1 at mid-link
/// (normal perpendicular to the link, facing the COM).
pub fn random_planar_grasp(rng: &mut SplitMix64, contacts_per_finger: usize) -> PlanarGrasp {
    let (mass, izz) = r1_object();
    let th0 = rng.range(0.0, 2.0 * PI);
    let ths = [th0, th0 + PI + rng.range(-0.6, 0.6)];
    let mut fingers = Vec::new();
    let mut qs = Vec::new();
    let mut contacts = Vec::new();
    for (f, th) in ths.iter().enumerate() {
        let p = [0.03 * th.cos(), 0.03 * th.sin()];
        let q2 = rng.range(0.4, 2.4) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        let q = [rng.range(-PI, PI), q2];
        let mut fi = PlanarFinger::r1([0.0, 0.0]);
        let off = fi.tip_offset(q);
        fi.base = [p[0] - off[0], p[1] - off[1]];
        if contacts_per_finger >= 2 {
            let s = 0.025;
            let pt = fi.point(q, 0, s);
            let perp = [-q[0].sin(), q[0].cos()];
            let sgn = if perp[0] * (0.0 - pt[0]) + perp[1] * (0.0 - pt[1]) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            contacts.push(PlanarContact {
                finger: f,
                link: 0,
                s,
                normal: [sgn * perp[0], sgn * perp[1]],
            });
        }
        contacts.push(PlanarContact {
            finger: f,
            link: 1,
            s: fi.len[1],
            normal: [-th.cos(), -th.sin()],
        });
        fingers.push(fi);
        qs.push(q);
    }
    PlanarGrasp {
        fingers,
        q: qs,
        contacts,
        com: [0.0, 0.0],
        mass,
        izz,
        mu: 0.5,
    }
}

/// A random spatial grasp (3 fingers x 3 joints, fingertip contacts below the
/// equator of a sphere of radius 0.03 m, inward normals, mu = 0.5) with one
/// vertex `(r_dd, w_d, g_r)` (4 N upward load plus small random parts).
pub fn random_spatial_instance(
    rng: &mut SplitMix64,
    cone: ConeKind,
) -> (Sub2Instance, DVec, DVec, DVec) {
    let (nf, nj) = (3, 3);
    let m = nf * nj;
    let mut m_r = DMat::zeros(m, m);
    let mut j = DMat::zeros(3 * nf, m);
    let mut pts = Vec::new();
    let mut normals = Vec::new();
    for f in 0..nf {
        let a = DMat::from_fn(nj, nj, |_, _| rng.range(-1.0, 1.0));
        let mf = (&a * a.transpose()) * 1e-4 + DMat::identity(nj, nj) * 2e-5;
        let jf = DMat::identity(3, nj) * 0.05 + DMat::from_fn(3, nj, |_, _| rng.range(-0.02, 0.02));
        m_r.view_mut((f * nj, f * nj), (nj, nj)).copy_from(&mf);
        j.view_mut((3 * f, f * nj), (3, nj)).copy_from(&jf);
        let az = 2.0 * PI * f as f64 / nf as f64 + rng.range(-0.3, 0.3);
        let el = rng.range(-0.6, -0.2);
        let p = [
            0.03 * el.cos() * az.cos(),
            0.03 * el.cos() * az.sin(),
            0.03 * el.sin(),
        ];
        normals.push(DVec::from_vec(vec![
            -p[0] / 0.03,
            -p[1] / 0.03,
            -p[2] / 0.03,
        ]));
        pts.push(p);
    }
    let mass = 4.0 / 9.81;
    let mut m_b = DMat::zeros(6, 6);
    for a in 0..3 {
        m_b[(a, a)] = mass;
        m_b[(a + 3, a + 3)] = 2.0 / 5.0 * mass * 0.03 * 0.03;
    }
    let inst = Sub2Instance {
        m_r,
        j,
        g: grasp_matrix_spatial(&pts, [0.0; 3]),
        m_b,
        normals,
        mu: vec![0.5; nf],
        cone,
        fingers: Some(FingerStructure {
            joints: vec![nj; nf],
            contact_finger: (0..nf).collect(),
        }),
    };
    let (r_dd, w_d, g_r) = random_spatial_vertex(rng, m, 0.5, 0.01);
    (inst, r_dd, w_d, g_r)
}

/// A random spatial vertex `(r_dd, w_d, g_r)` for `m` joints, drawn in this
/// order: `r_dd` uniform in `[-0.5, 0.5]^6` (m/s^2, rad/s^2); `w_d` = a force
/// uniform in `[-force, force]^3` plus 4 N upward and a moment uniform in
/// `[-moment, moment]^3` (N, N m); `g_r` uniform in `[-0.02, 0.02]^m` (N m).
pub fn random_spatial_vertex(
    rng: &mut SplitMix64,
    m: usize,
    force: f64,
    moment: f64,
) -> (DVec, DVec, DVec) {
    let r_dd = DVec::from_fn(6, |_, _| rng.range(-0.5, 0.5));
    let mut w_d = DVec::from_fn(6, |i, _| {
        if i < 3 {
            rng.range(-force, force)
        } else {
            rng.range(-moment, moment)
        }
    });
    w_d[2] += 4.0;
    let g_r = DVec::from_fn(m, |_, _| rng.range(-0.02, 0.02));
    (r_dd, w_d, g_r)
}

/// The mixed test set of the `sub2` unit tests: 12 planar grasps (one and
/// two contacts per finger alternating; `r_dd = 0` for two contacts per
/// finger, where a finger moves rigidly with the object) and 6 spatial ones
/// (exact cones, every third an inscribed 8-facet pyramid), seed 42.
pub fn random_instances() -> Vec<(Sub2Instance, DVec, DVec, DVec)> {
    let mut rng = SplitMix64::new(42);
    let mut out = Vec::new();
    for i in 0..12 {
        let g = random_planar_grasp(&mut rng, 1 + i % 2);
        let mut r_dd = DVec::from_column_slice(&[
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
        ]);
        if i % 2 == 1 {
            // A finger with two contacts moves rigidly with the object:
            // only r_dd = 0 is kinematically possible here.
            r_dd.fill(0.0);
        }
        let a = rng.range(0.0, std::f64::consts::PI);
        let w_d = DVec::from_column_slice(&[4.0 * a.cos(), 4.0 * a.sin(), 0.0]);
        let g_r = g.gravity_torque([0.0, -9.81]);
        out.push((g.instance(), r_dd, w_d, g_r));
    }
    for i in 0..6 {
        let cone = if i % 3 == 2 {
            ConeKind::Pyramid {
                edges: 8,
                placement: PyramidPlacement::Inscribed,
            }
        } else {
            ConeKind::Exact
        };
        out.push(random_spatial_instance(&mut rng, cone));
    }
    out
}
