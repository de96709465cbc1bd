//! Loading, repair, splitting and mass properties of objects.

use approx::assert_relative_eq;
use geometry::mesh::{TriMeshData, V3};
use geometry::*;
use std::io::Write;
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("graspsynth-geometry-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_stl_binary(path: &Path, m: &TriMeshData) {
    let tris: Vec<stl_io::Triangle> = (0..m.triangles.len())
        .map(|t| {
            let c = m.corners(t);
            let n = m.cross(t).normalize();
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: c.map(|p| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])),
            }
        })
        .collect();
    let mut f = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut f, tris.iter()).unwrap();
}

fn write_stl_ascii(path: &Path, m: &TriMeshData) {
    let mut s = String::from("solid test\n");
    for t in 0..m.triangles.len() {
        let c = m.corners(t);
        s += "facet normal 0 0 0\nouter loop\n";
        for p in c {
            s += &format!("vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid test\n";
    std::fs::write(path, s).unwrap();
}

fn box_mesh(size: V3, offset: V3) -> TriMeshData {
    let mut m = TriMeshData::cuboid(size);
    for p in &mut m.vertices {
        p.coords += offset;
    }
    m
}

#[test]
fn stl_binary_and_ascii_box_mass_properties() {
    let d = tmpdir("stl");
    let size = V3::new(0.1, 0.2, 0.3);
    let m = box_mesh(size, V3::new(0.5, 0.0, 0.0));
    for (name, ascii) in [("b.stl", false), ("a.stl", true)] {
        let p = d.join(name);
        if ascii {
            write_stl_ascii(&p, &m)
        } else {
            write_stl_binary(&p, &m)
        }
        let o = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap();
        assert_eq!(o.pieces.len(), 1);
        assert!(o.pieces[0].convex && o.pieces[0].closed);
        let mass = 1000.0 * 0.1 * 0.2 * 0.3;
        assert_relative_eq!(o.mass.mass, mass, max_relative = 1e-5);
        assert_relative_eq!(o.mass.p_OC, V3::new(0.5, 0.0, 0.0), epsilon = 1e-6);
        let (a, b, c) = (size.x, size.y, size.z);
        let expect = V3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (mass / 12.0);
        assert_relative_eq!(o.mass.I_C.diagonal(), expect, max_relative = 1e-4);
        assert!(o.mass.I_C[(0, 1)].abs() < 1e-9);
    }
}

#[test]
fn mesh_in_mm_with_scale_and_mass_overrides() {
    let d = tmpdir("scale");
    let p = d.join("mm.stl");
    write_stl_binary(&p, &box_mesh(V3::new(100.0, 100.0, 100.0), V3::zeros()));
    let spec = MassSpec {
        mass: Some(2.0),
        p_OC: Some(V3::new(0.01, 0.0, 0.0)),
        I_C: None,
        ..Default::default()
    };
    let o = load_object_mesh(&p, V3::repeat(0.001), spec).unwrap();
    assert_relative_eq!(o.aabb.maxs.x, 0.05, epsilon = 1e-9);
    assert_eq!(o.mass.mass, 2.0);
    assert_eq!(o.mass.p_OC, V3::new(0.01, 0.0, 0.0));
    // Inertia of the uniform cube shifted (parallel axis) to the given COM.
    let i0 = 2.0 * (0.01 + 0.01) / 12.0;
    assert_relative_eq!(o.mass.I_C[(0, 0)], i0, max_relative = 1e-4);
    assert_relative_eq!(o.mass.I_C[(1, 1)], i0 + 2.0 * 1e-4, max_relative = 1e-4);
    let full = MassSpec {
        mass: Some(1.0),
        p_OC: Some(V3::zeros()),
        I_C: Some(nalgebra::Matrix3::identity() * 1e-3),
        ..Default::default()
    };
    let o = load_object_mesh(&p, V3::repeat(0.001), full).unwrap();
    assert_eq!(o.mass.I_C, nalgebra::Matrix3::identity() * 1e-3);
}

/// OBJ with colour vertices, two groups, quads, and one face wound the wrong way.
const CUBE_OBJ: &str = "# cube
o cube
v 0 0 0 1 0 0
v 1 0 0 1 0 0
v 1 1 0 1 0 0
v 0 1 0 1 0 0
v 0 0 1 0 1 0
v 1 0 1 0 1 0
v 1 1 1 0 1 0
v 0 1 1 0 1 0
g bottom_top
f 1 4 3 2
f 5 6 7 8
g sides
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
";

#[test]
fn obj_with_colours_groups_quads_and_bad_winding() {
    let d = tmpdir("obj");
    let p = d.join("cube.obj");
    // Flip the winding of the last side quad.
    let text = CUBE_OBJ.replace("f 4 1 5 8", "f 8 5 1 4");
    std::fs::write(&p, text).unwrap();
    let o = load_object_mesh(&p, V3::repeat(0.1), MassSpec::default()).unwrap();
    assert_eq!(o.surface.mesh.triangles.len(), 12);
    assert_eq!(o.pieces.len(), 1);
    assert!(o.pieces[0].convex);
    assert!(o.report.triangles_flipped >= 2, "{:?}", o.report);
    let c = V3::repeat(0.05);
    for t in 0..12 {
        let [a, b, cc] = o.surface.mesh.corners(t);
        let centre = (a.coords + b.coords + cc.coords) / 3.0;
        assert!(
            o.surface.normals[t].dot(&(centre - c)) > 0.0,
            "triangle {t} faces inward"
        );
    }
    assert_relative_eq!(o.mass.mass, 1.0, max_relative = 1e-9); // 0.1^3 m^3 * 1000
}

#[test]
fn degenerate_inputs_give_clear_errors_or_repairs() {
    let d = tmpdir("degenerate");
    // Empty files.
    let p = d.join("empty.stl");
    std::fs::File::create(&p).unwrap();
    let e = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap_err();
    assert!(matches!(e, GeometryError::EmptyMesh { .. }), "{e}");
    assert!(e.to_string().contains("empty.stl"));
    let p = d.join("empty.obj");
    std::fs::File::create(&p).unwrap();
    let e = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap_err();
    assert!(matches!(e, GeometryError::EmptyMesh { .. }), "{e}");
    // NaN coordinate.
    let p = d.join("nan.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap_err();
    assert!(
        matches!(e, GeometryError::NonFiniteVertex { vertex: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("nan.obj") && e.to_string().contains("vertex 1"));
    // Zero-area triangles are removed (documented repair).
    let p = d.join("zero.obj");
    let text =
        format!("{CUBE_OBJ}v 2 0 0 1 1 1\nv 3 0 0 1 1 1\nv 4 0 0 1 1 1\nf 9 10 11\nf 1 1 2\n");
    std::fs::write(&p, text).unwrap();
    let o = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap();
    assert_eq!(o.report.degenerate_removed, 2);
    assert_eq!(o.pieces.len(), 1);
    // Only degenerate triangles: error.
    let p = d.join("onlyzero.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    let e = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap_err();
    assert!(matches!(e, GeometryError::EmptyMesh { .. }), "{e}");
    // Non-closed surface where a closed one is needed (mass from the mesh).
    let p = d.join("open.obj");
    std::fs::write(
        &p,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 0.3\nf 1 2 5\nf 2 3 5\nf 3 4 5\n",
    )
    .unwrap();
    let e = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap_err();
    assert!(matches!(e, GeometryError::NotClosed { .. }), "{e}");
    // ... fine when all three are given.
    let spec = MassSpec {
        mass: Some(1.0),
        p_OC: Some(V3::zeros()),
        I_C: Some(nalgebra::Matrix3::identity()),
        ..Default::default()
    };
    let o = load_object_mesh(&p, V3::repeat(1.0), spec).unwrap();
    assert!(!o.pieces[0].closed && !o.pieces[0].convex);
    // Bad values.
    let e = load_object_mesh(&p, V3::new(1.0, 0.0, 1.0), spec).unwrap_err();
    assert!(matches!(e, GeometryError::BadValue { .. }), "{e}");
    let e = load_object_mesh(&d.join("missing.stl"), V3::repeat(1.0), spec).unwrap_err();
    assert!(matches!(e, GeometryError::Io { .. }), "{e}");
    let e = load_object_mesh(&d.join("x.dae"), V3::repeat(1.0), spec).unwrap_err();
    assert!(matches!(e, GeometryError::UnsupportedFormat { .. }), "{e}");
    let bad_mass = MassSpec {
        mass: Some(-1.0),
        ..spec
    };
    assert!(load_object_mesh(&p, V3::repeat(1.0), bad_mass).is_err());
}

#[test]
fn components_split_into_convex_pieces_and_trimesh() {
    let d = tmpdir("split");
    // Two disjoint boxes and two boxes fused along a shared face, in one file.
    let mut m = box_mesh(V3::repeat(0.1), V3::zeros());
    m.append(&box_mesh(V3::repeat(0.1), V3::new(0.3, 0.0, 0.0)));
    m.append(&box_mesh(V3::repeat(0.1), V3::new(0.0, 0.3, 0.0)));
    m.append(&box_mesh(V3::repeat(0.1), V3::new(0.0, 0.4, 0.0)));
    let p = d.join("four.stl");
    write_stl_binary(&p, &m);
    let o = load_object_mesh(&p, V3::repeat(1.0), MassSpec::default()).unwrap();
    assert_eq!(o.pieces.len(), 4, "{:?}", o.pieces);
    assert!(o.pieces.iter().all(|p| p.convex && p.closed));
    assert_relative_eq!(o.mass.mass, 4.0, max_relative = 1e-5);
    // A closed non-convex L shape: one trimesh piece, mass from the trimesh.
    let l = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n\
             v 0 0 1\nv 2 0 1\nv 2 1 1\nv 1 1 1\nv 1 2 1\nv 0 2 1\n\
             f 1 6 5 4 3 2\nf 7 8 9 10 11 12\n\
             f 1 2 8 7\nf 2 3 9 8\nf 3 4 10 9\nf 4 5 11 10\nf 5 6 12 11\nf 6 1 7 12\n";
    let p = d.join("l.obj");
    std::fs::write(&p, l).unwrap();
    let o = load_object_mesh(&p, V3::repeat(0.1), MassSpec::default()).unwrap();
    assert_eq!(o.pieces.len(), 1);
    assert!(!o.pieces[0].convex && o.pieces[0].closed);
    assert_relative_eq!(o.mass.mass, 3.0, max_relative = 1e-6); // 3 unit cubes of 0.1 m
    assert_relative_eq!(
        o.mass.p_OC,
        V3::new(0.5 / 0.6, 0.5 / 0.6, 0.5) * 0.1,
        epsilon = 1e-9
    );
}

#[test]
fn urdf_object_with_origin_offset_and_mass() {
    let d = tmpdir("urdf");
    write_stl_binary(
        &d.join("box.stl"),
        &box_mesh(V3::new(0.1, 0.1, 0.1), V3::zeros()),
    );
    let urdf = r#"<robot name="thing"><link name="base_link">
        <visual><origin xyz="0.1 0 0"/><geometry><mesh filename="box.stl" scale="1 1 1"/></geometry></visual>
        <collision><origin xyz="0.1 0 0" rpy="0 0 0"/><geometry><mesh filename="box.stl" scale="1 1 1"/></geometry></collision>
        <inertial><mass value="0.25"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
        </link></robot>"#;
    let p = d.join("thing.urdf");
    std::fs::write(&p, urdf).unwrap();
    let o = load_object_urdf(&p, &UrdfObjectOptions::default()).unwrap();
    assert_eq!(o.name, "thing");
    assert_eq!(o.mass.mass, 0.25);
    assert_relative_eq!(o.mass.p_OC, V3::new(0.1, 0.0, 0.0), epsilon = 1e-7);
    assert_relative_eq!(o.mass.I_C[(0, 0)], 0.25 * 0.02 / 12.0, max_relative = 1e-4);
    assert_relative_eq!(o.aabb.mins.x, 0.05, epsilon = 1e-7);
    let o = load_object_urdf(
        &p,
        &UrdfObjectOptions {
            use_urdf_inertia: true,
            surface: SurfaceSource::Visual,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(o.mass.I_C[(0, 0)], 1e-3);
    assert!(!o.surface.from_pieces);
    // Two links: refused, naming the file.
    let two = urdf.replace("</link></robot>", "</link><link name=\"b\"/></robot>");
    let p2 = d.join("two.urdf");
    std::fs::File::create(&p2)
        .unwrap()
        .write_all(two.as_bytes())
        .unwrap();
    let e = load_object_urdf(&p2, &UrdfObjectOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("two.urdf") && e.to_string().contains("exactly one link"),
        "{e}"
    );
}

#[test]
fn planar_outline_properties() {
    let r = PlanarOutline::rectangle("r1", 0.05, 0.1).unwrap();
    assert_relative_eq!(r.area(), 0.005, epsilon = 1e-15);
    assert_relative_eq!(r.perimeter(), 0.3, epsilon = 1e-15);
    assert!(r.is_convex());
    let m = 4.0 / 9.81;
    assert_relative_eq!(
        r.uniform_izz(m),
        m * (0.05f64.powi(2) + 0.1f64.powi(2)) / 12.0,
        max_relative = 1e-12
    );
    // Clockwise input is reversed, keeping vertex 0.
    let v = vec![V2(0.0, 0.0), V2(0.0, 1.0), V2(1.0, 1.0), V2(1.0, 0.0)];
    let o = PlanarOutline::new("cw", v).unwrap();
    assert!(o.signed_area() > 0.0);
    assert_eq!(o.vertices[0], V2(0.0, 0.0));
    // Self-intersecting and degenerate outlines are refused.
    let bow = vec![V2(0.0, 0.0), V2(1.0, 1.0), V2(1.0, 0.0), V2(0.0, 1.0)];
    assert!(PlanarOutline::new("bow", bow).is_err());
    assert!(PlanarOutline::new("line", vec![V2(0.0, 0.0), V2(1.0, 0.0), V2(2.0, 0.0)]).is_err());
    assert!(
        PlanarOutline::new("nan", vec![V2(0.0, 0.0), V2(f64::NAN, 0.0), V2(2.0, 1.0)]).is_err()
    );
    let concave = vec![
        V2(0.0, 0.0),
        V2(2.0, 0.0),
        V2(2.0, 2.0),
        V2(1.0, 1.0),
        V2(0.0, 2.0),
    ];
    assert!(!PlanarOutline::new("c", concave).unwrap().is_convex());
}

#[allow(non_snake_case)]
fn V2(x: f64, y: f64) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(x, y)
}
