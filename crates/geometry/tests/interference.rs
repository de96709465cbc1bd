//! Interference and link contacts against analytic answers, on a small
//! synthetic hand (two 2-link fingers: a box link and a ball tip).

mod common;

use approx::assert_relative_eq;
use geometry::mesh::{TriMeshData, V3};
use geometry::*;
use model::math::Iso3;
use model::{FingerDesc, Hand, HandData, HandDesc, PackagePaths};
use std::path::Path;

const HAND: &str = r#"<robot name="test_hand">
  <link name="palm"><collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
  <link name="f1_l1"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.01 0.06"/></geometry></collision></link>
  <link name="f1_tip"><collision><geometry><sphere radius="0.008"/></geometry></collision></link>
  <link name="f2_l1"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.01 0.06"/></geometry></collision></link>
  <link name="f2_tip"><collision><geometry><sphere radius="0.008"/></geometry></collision></link>
  <joint name="f1_j1" type="revolute"><parent link="palm"/><child link="f1_l1"/><origin xyz="0.05 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="f1_j2" type="revolute"><parent link="f1_l1"/><child link="f1_tip"/><origin xyz="0 0 0.07"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="f2_j1" type="revolute"><parent link="palm"/><child link="f2_l1"/><origin xyz="-0.05 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="f2_j2" type="revolute"><parent link="f2_l1"/><child link="f2_tip"/><origin xyz="0 0 0.07"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn hand() -> Hand {
    let finger = |n: &str, tip: &str| FingerDesc {
        name: n.into(),
        tip_link: tip.into(),
        tip_point: [0.0; 3],
        tip_radius: 0.008,
    };
    let desc = HandDesc {
        palm: Some("palm".into()),
        fingers: vec![finger("f1", "f1_tip"), finger("f2", "f2_tip")],
        ..Default::default()
    };
    model::hand_from_urdf_str(
        HAND,
        Path::new("<test_hand>"),
        &desc,
        &PackagePaths::default(),
    )
    .unwrap()
}

/// A 0.04 m cube object.
fn cube() -> ObjectModel {
    common::object_named("cube", TriMeshData::cuboid(V3::repeat(0.04)))
}

struct Rig {
    hand: Hand,
    shapes: HandShapes,
    data: HandData,
    scratch: CheckScratch,
    object: ObjectModel,
}

impl Rig {
    fn new() -> Self {
        let hand = hand();
        let shapes = HandShapes::new(&hand).unwrap();
        let data = HandData::new(&hand);
        let scratch = CheckScratch::new(&shapes);
        Self {
            hand,
            shapes,
            data,
            scratch,
            object: cube(),
        }
    }

    /// Check at q with the palm at the world origin and the cube centred at `c_W`.
    #[allow(non_snake_case)]
    fn check(
        &mut self,
        q: &[f64],
        c_W: V3,
        tips: &[Option<TipContact>],
    ) -> Result<Vec<LinkContact>, PruneReason> {
        model::forward_kinematics(&self.hand, &mut self.data, q);
        let x_wo = Iso3::translation(c_W.x, c_W.y, c_W.z);
        self.shapes
            .check(
                &self.hand,
                &self.data,
                &Iso3::identity(),
                &self.object,
                &x_wo,
                tips,
                &CheckTolerances::default(),
                &mut self.scratch,
            )
            .map(|c| c.to_vec())
    }
}

#[test]
fn box_link_distance_contact_and_penetration() {
    let mut r = Rig::new();
    let q = [0.0; 4];
    let link = r.hand.link_index("f1_l1").unwrap();
    // f1_l1 occupies x in [0.045, 0.055], z in [0, 0.06]. Cube face at x = 0.055 + g.
    let at = |g: f64| V3::new(0.055 + g + 0.02, 0.0, 0.03);
    assert_eq!(r.check(&q, at(0.002), &[None, None]).unwrap(), vec![]);
    for g in [0.0005, 0.0, -0.0005] {
        let c = r.check(&q, at(g), &[None, None]).unwrap();
        assert_eq!(c.len(), 1, "gap {g}: {c:?}");
        let c = c[0];
        assert_eq!((c.finger, c.link), (0, link));
        assert_relative_eq!(c.distance, g, epsilon = 1e-9);
        assert_relative_eq!(c.n_W, V3::new(-1.0, 0.0, 0.0), epsilon = 1e-9);
        assert_relative_eq!(c.p_W.x, 0.055 + g, epsilon = 1e-9);
        assert_relative_eq!(c.p_L.x, 0.005, epsilon = 1e-9); // the link's +x face
        assert!(c.p_L.z >= 0.01 - 1e-9 && c.p_L.z <= 0.05 + 1e-9);
    }
    assert_eq!(
        r.check(&q, at(-0.003), &[None, None]),
        Err(PruneReason::FingerObject { finger: 0, link })
    );
}

#[test]
fn ball_tip_distance_and_tip_ball_rule() {
    let mut r = Rig::new();
    let q = [0.0; 4];
    let tip = r.hand.link_index("f1_tip").unwrap();
    // Tip ball centre (0.05, 0, 0.07), r = 0.008; cube bottom face at z = 0.078 + g.
    let at = |g: f64| V3::new(0.05, 0.0, 0.078 + g + 0.02);
    assert_eq!(r.check(&q, at(0.0015), &[None, None]).unwrap(), vec![]);
    // Without a tip contact the tip body is like any link: touching = link contact.
    let c = r.check(&q, at(0.0004), &[None, None]).unwrap();
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].link, tip);
    assert_relative_eq!(c[0].distance, 0.0004, epsilon = 1e-9);
    assert_relative_eq!(c[0].n_W, V3::new(0.0, 0.0, -1.0), epsilon = 1e-9);
    assert_relative_eq!(c[0].p_L, V3::new(0.0, 0.0, 0.008), epsilon = 1e-9);
    // With the tip contact at the touching point: no extra contact while the
    // ball is within the tolerance (1 mm) of the surface ...
    let t = TipContact {
        p_W: V3::new(0.05, 0.0, 0.078),
        n_W: V3::new(0.0, 0.0, -1.0),
    };
    assert_eq!(r.check(&q, at(0.0), &[Some(t), None]).unwrap(), vec![]);
    assert_eq!(r.check(&q, at(-0.0009), &[Some(t), None]).unwrap(), vec![]);
    // ... but the tip ball itself 2 mm deep at its own contact is interference
    // (issue 11: the tip zone no longer excuses penetration).
    assert_eq!(
        r.check(&q, at(-0.002), &[Some(t), None]),
        Err(PruneReason::FingerObject {
            finger: 0,
            link: tip
        })
    );
    assert_relative_eq!(
        tip_error(&r.hand, &r.data, &Iso3::identity(), 0, &t),
        0.0,
        epsilon = 1e-12
    );
    assert_relative_eq!(
        tip_center(&t.p_W, &t.n_W, 0.008),
        V3::new(0.05, 0.0, 0.07),
        epsilon = 1e-15
    );
    // Tip contact expected elsewhere (2 cm away) and the ball 3 mm deep: interference.
    let far = TipContact {
        p_W: V3::new(0.07, 0.0, 0.078),
        ..t
    };
    assert_eq!(
        r.check(&q, at(-0.003), &[Some(far), None]),
        Err(PruneReason::FingerObject {
            finger: 0,
            link: tip
        })
    );
}

#[test]
fn palm_finger_finger_and_joint_limits() {
    let mut r = Rig::new();
    let far = V3::new(0.0, 0.5, 0.0);
    // Palm (half 0.01) vs cube (half 0.02) centred at y = 0.0305: touching (0.5 mm gap) is fine.
    assert_eq!(
        r.check(&[0.0; 4], V3::new(0.0, 0.0305, 0.0), &[None, None])
            .unwrap(),
        vec![]
    );
    assert_eq!(
        r.check(&[0.0; 4], V3::new(0.0, 0.027, 0.0), &[None, None]),
        Err(PruneReason::PalmObject { link: 0 })
    );
    // Fingers leaning into each other cross.
    let res = r.check(&[-1.0, 0.0, 1.0, 0.0], far, &[None, None]);
    assert!(
        matches!(res, Err(PruneReason::FingerFinger { .. })),
        "{res:?}"
    );
    assert_eq!(res.unwrap_err().kind(), PruneKind::FingerFinger);
    // Slightly leaning: free.
    assert_eq!(
        r.check(&[-0.2, 0.0, 0.2, 0.0], far, &[None, None]).unwrap(),
        vec![]
    );
    // Joint limits first.
    assert_eq!(
        r.check(&[0.0, 0.0, 1.2, 0.0], far, &[None, None]),
        Err(PruneReason::JointLimit { coordinate: 2 })
    );
}

#[test]
fn object_pose_and_palm_pose_compose() {
    // Same relative configuration, both poses moved by one rigid motion: same answer.
    let mut r = Rig::new();
    let q = [0.0; 4];
    model::forward_kinematics(&r.hand, &mut r.data, &q);
    let x_po = Iso3::translation(0.055 + 0.0005 + 0.02, 0.0, 0.03);
    let g = Iso3::new(V3::new(0.3, -0.2, 0.1), V3::new(0.4, -0.5, 1.1));
    let c = r
        .shapes
        .check(
            &r.hand,
            &r.data,
            &g,
            &r.object,
            &(g * x_po),
            &[None, None],
            &CheckTolerances::default(),
            &mut r.scratch,
        )
        .unwrap()
        .to_vec();
    assert_eq!(c.len(), 1);
    assert_relative_eq!(c[0].distance, 0.0005, epsilon = 1e-9);
    assert_relative_eq!(
        c[0].n_W,
        g.rotation * V3::new(-1.0, 0.0, 0.0),
        epsilon = 1e-9
    );
}

#[test]
fn r1_urdf_links_are_segments() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/planar_two_finger.urdf");
    let hand = model::load_hand(&p, &model::LoadOptions::default()).unwrap();
    let s = HandShapes::new(&hand).unwrap();
    let segs = s
        .shapes
        .iter()
        .filter(|l| l.shape.shape_type() == parry3d_f64::shape::ShapeType::Segment)
        .count();
    assert_eq!(segs, 4);
    // The segment runs from the joint to the link end along the link's x axis.
    let l = s
        .shapes
        .iter()
        .find(|l| l.shape.shape_type() == parry3d_f64::shape::ShapeType::Segment)
        .unwrap();
    let seg = l.shape.as_segment().unwrap();
    let (a, b) = (l.X_LS * seg.a, l.X_LS * seg.b);
    let (lo, hi) = if a.x < b.x { (a, b) } else { (b, a) };
    assert_relative_eq!(lo.coords, V3::zeros(), epsilon = 1e-12);
    assert_relative_eq!(hi.coords, V3::new(0.05, 0.0, 0.0), epsilon = 1e-12);
}

/// Two 0.04 m cubes (two object pieces) centred at `a` and `b`.
fn two_cubes(a: V3, b: V3) -> ObjectModel {
    let one = TriMeshData::cuboid(V3::repeat(0.04));
    let mut m = TriMeshData {
        vertices: vec![],
        triangles: vec![],
    };
    for c in [a, b] {
        let off = m.vertices.len() as u32;
        m.vertices.extend(one.vertices.iter().map(|p| p + c));
        m.triangles.extend(
            one.triangles
                .iter()
                .map(|t| [t[0] + off, t[1] + off, t[2] + off]),
        );
    }
    common::object_named("two cubes", m)
}

#[test]
fn tip_ball_overlapping_a_second_piece_is_interference() {
    // The case of tasks/spatial_mug.toml's old rank 1 (issue 11): the tip
    // ball touches its contact piece exactly but overlaps a second piece.
    let mut r = Rig::new();
    let q = [0.0; 4];
    let tip = r.hand.link_index("f1_tip").unwrap();
    // Ball centre (0.05, 0, 0.07), r = 0.008. Piece A: bottom face at z = 0.078
    // (touching the ball's top). Piece B (z in [0.037, 0.077]): its -y face at
    // y = 0.008 - o, overlapping the ball by o (m) sideways.
    let t = TipContact {
        p_W: V3::new(0.05, 0.0, 0.078),
        n_W: V3::new(0.0, 0.0, -1.0),
    };
    let a = V3::new(0.05, 0.0, 0.078 + 0.02);
    for (o, bad) in [(-0.001, false), (0.0008, false), (0.0037, true)] {
        let b = V3::new(0.05, 0.008 - o + 0.02, 0.057);
        r.object = two_cubes(a, b);
        assert_eq!(r.object.pieces.len(), 2);
        let res = r.check(&q, V3::zeros(), &[Some(t), None]);
        if bad {
            assert_eq!(
                res,
                Err(PruneReason::FingerObject {
                    finger: 0,
                    link: tip
                }),
                "overlap {o}"
            );
        } else {
            assert!(res.is_ok(), "overlap {o}: {res:?}");
        }
    }
}
