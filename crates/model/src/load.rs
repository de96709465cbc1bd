//! Building a [`Hand`] from a URDF file and an optional hand description.

use crate::description::{FingerDesc, HandDesc};
use crate::error::ModelError;
use crate::hand::{
    CollisionDesc, Finger, GeometryDesc, Hand, Inertial, Joint, JointCoord, JointKind, Link,
};
use crate::math::{iso_from_xyz_rpy, Mat3, Vec3};
use crate::resolve::{resolve_uri, PackagePaths};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Options for loading a hand.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// The hand description; `None` = look for `<urdf stem>.toml` next to the
    /// URDF, else use the default (every leaf chain with a moving joint).
    pub description: Option<HandDesc>,
    /// Where `package://` URIs are searched besides upward from the URDF.
    pub packages: PackagePaths,
    /// Do not look for a description next to the URDF.
    pub no_auto_description: bool,
}

/// Load a hand from a URDF file. A hand description `<stem>.toml` next to the
/// URDF is used when `opts.description` is `None`.
pub fn load_hand(urdf: &Path, opts: &LoadOptions) -> Result<Hand, ModelError> {
    let text = std::fs::read_to_string(urdf).map_err(|source| ModelError::Io {
        path: urdf.to_path_buf(),
        source,
    })?;
    let mut note = None;
    let desc = match &opts.description {
        Some(d) => d.clone(),
        None => {
            let side = urdf.with_extension("toml");
            let side_text = (!opts.no_auto_description && side.is_file())
                .then(|| std::fs::read_to_string(&side).ok())
                .flatten();
            match side_text {
                Some(t) if crate::description::looks_like_task(&t) => {
                    note = Some(format!(
                        "{}: a task file, not a hand description; not used as the description of {} (every leaf chain with a moving joint is a finger; name a description with [hand] description or --hand)",
                        side.display(),
                        urdf.display()
                    ));
                    HandDesc::default()
                }
                Some(t) => HandDesc::from_toml_str(&t, &side)?,
                None => HandDesc::default(),
            }
        }
    };
    let mut hand = hand_from_urdf_str(&text, urdf, &desc, &opts.packages)?;
    if let Some(n) = note {
        hand.warnings.insert(0, n);
    }
    Ok(hand)
}

/// The XML parser's message, with where the file ends when the message
/// gives no position (a truncated file says only "no elements found").
fn xml_error_message(text: &str, message: &str) -> String {
    if message.to_ascii_lowercase().contains("line") {
        return message.to_string();
    }
    let lines = text.lines().count().max(1);
    let end = text.trim_end();
    if end.is_empty() {
        format!("{message} (the file is empty)")
    } else if !end.ends_with("</robot>") && !end.ends_with("/>") {
        format!(
            "{message} (at the end of the file, line {lines}: no closing </robot>, the file looks truncated)"
        )
    } else {
        format!("{message} (the file has {lines} lines)")
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Build a hand from URDF text; `path` is the file the text came from (mesh
/// URIs are resolved relative to its directory, messages name it).
pub fn hand_from_urdf_str(
    text: &str,
    path: &Path,
    desc: &HandDesc,
    packages: &PackagePaths,
) -> Result<Hand, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Urdf {
        path: path.to_path_buf(),
        message: xml_error_message(text, &e.to_string()),
    })?;
    let urdf_dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let desc_path = desc.source.clone().unwrap_or_else(|| path.to_path_buf());
    let mut warnings = Vec::new();
    // Mimic elements by joint name (one hash look-up per joint, not a scan).
    let mimics: HashMap<&str, &urdf_rs::Mimic> = robot
        .joints
        .iter()
        .filter_map(|j| j.mimic.as_ref().map(|m| (j.name.as_str(), m)))
        .collect();
    let mimic_of = |name: &str| mimics.get(name).copied();

    // --- Links by name.
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if by_name.insert(l.name.as_str(), i).is_some() {
            return Err(ModelError::Urdf {
                path: path.to_path_buf(),
                message: format!("link '{}' is defined twice", l.name),
            });
        }
    }
    if robot.links.is_empty() {
        return Err(ModelError::Urdf {
            path: path.to_path_buf(),
            message: "no <link> elements".into(),
        });
    }

    // --- Joints: endpoints exist, each link has at most one parent.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut joint_by_name: HashMap<&str, usize> = HashMap::new();
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_by_name.insert(j.name.as_str(), ji).is_some() {
            return Err(ModelError::BadJoint {
                path: path.to_path_buf(),
                joint: j.name.clone(),
                what: "joint name used twice".into(),
            });
        }
        // The index of the joint's `role` link `link`.
        let end = |role: &'static str, link: &String| {
            by_name
                .get(link.as_str())
                .copied()
                .ok_or_else(|| ModelError::MissingLink {
                    path: path.to_path_buf(),
                    joint: j.name.clone(),
                    role,
                    link: link.clone(),
                })
        };
        let p = end("parent", &j.parent.link)?;
        let c = end("child", &j.child.link)?;
        if p == c {
            return Err(ModelError::KinematicLoop {
                path: path.to_path_buf(),
                detail: format!(
                    "joint '{}' connects link '{}' to itself",
                    j.name, j.parent.link
                ),
            });
        }
        if let Some(other) = parent_joint[c] {
            return Err(ModelError::KinematicLoop {
                path: path.to_path_buf(),
                detail: format!(
                    "link '{}' is the child of two joints, '{}' and '{}'",
                    j.child.link, robot.joints[other].name, j.name
                ),
            });
        }
        parent_joint[c] = Some(ji);
    }
    let parent_of =
        |l: usize| parent_joint[l].map(|j| by_name[robot.joints[j].parent.link.as_str()]);
    // Cycles: following parents from any link must end at a root. Each link
    // is walked once (state 1: on the current walk, 2: reaches a root), so
    // this is linear in the number of links.
    let mut state = vec![0u8; robot.links.len()];
    let mut walk = Vec::new();
    for start in 0..robot.links.len() {
        walk.clear();
        let mut k = start;
        loop {
            match state[k] {
                2 => break,
                1 => {
                    // Collect the cycle for the message.
                    let mut cyc = vec![robot.links[k].name.clone()];
                    let mut m = parent_of(k).expect("in cycle");
                    while m != k {
                        cyc.push(robot.links[m].name.clone());
                        m = parent_of(m).expect("in cycle");
                    }
                    return Err(ModelError::KinematicLoop {
                        path: path.to_path_buf(),
                        detail: format!(
                            "the joints form a cycle through links {}",
                            cyc.join(" <- ")
                        ),
                    });
                }
                _ => {}
            }
            state[k] = 1;
            walk.push(k);
            match parent_of(k) {
                Some(p) => k = p,
                None => break,
            }
        }
        for &w in &walk {
            state[w] = 2;
        }
    }

    // --- The palm.
    let palm_urdf = match &desc.palm {
        Some(name) => *by_name
            .get(name.as_str())
            .ok_or_else(|| ModelError::Description {
                path: desc_path.clone(),
                element: "palm".into(),
                what: format!("link '{name}' is not in {}", path.display()),
            })?,
        None => {
            let roots: Vec<usize> = (0..robot.links.len())
                .filter(|&l| parent_joint[l].is_none())
                .collect();
            if roots.len() != 1 {
                return Err(ModelError::Description {
                    path: desc_path.clone(),
                    element: "palm".into(),
                    what: format!(
                        "the URDF has {} root links ({}); name the palm in a hand description",
                        roots.len(),
                        roots
                            .iter()
                            .map(|&r| robot.links[r].name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
            roots[0]
        }
    };

    // --- Subtree of the palm, preorder (parents first), children in URDF order.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let p = by_name[j.parent.link.as_str()];
        children[p].push(ji);
    }
    let mut order: Vec<usize> = Vec::new(); // urdf link indices
    let mut stack = vec![palm_urdf];
    while let Some(l) = stack.pop() {
        order.push(l);
        for &ji in children[l].iter().rev() {
            stack.push(by_name[robot.joints[ji].child.link.as_str()]);
        }
    }
    let mut new_index: HashMap<usize, usize> = HashMap::new();
    for (n, &l) in order.iter().enumerate() {
        new_index.insert(l, n);
    }

    // --- Links and joints.
    let mut links = Vec::with_capacity(order.len());
    let mut joints: Vec<Joint> = Vec::with_capacity(order.len().saturating_sub(1));
    let mut massless = Vec::new();
    let mut implausible_links = Vec::new();
    let mut missing_visual = Vec::new();
    for (n, &l) in order.iter().enumerate() {
        let ul = &robot.links[l];
        let (inertial, implausible) = convert_inertial(ul, path)?;
        if let Some(w) = implausible {
            implausible_links.push(format!("'{}' ({w})", ul.name));
        }
        let has_inertial = !(ul.inertial.mass.value == 0.0
            && [
                ul.inertial.inertia.ixx,
                ul.inertial.inertia.iyy,
                ul.inertial.inertia.izz,
            ]
            .iter()
            .all(|&v| v == 0.0));
        if !has_inertial && n > 0 {
            massless.push(ul.name.clone());
        }
        let mut collisions = Vec::new();
        for c in &ul.collision {
            collisions.push(CollisionDesc {
                X_LG: pose(&c.origin, path, &ul.name)?,
                geometry: convert_geometry(&c.geometry, path, &ul.name, &urdf_dir, packages)?,
            });
        }
        for v in &ul.visual {
            if let urdf_rs::Geometry::Mesh { filename, .. } = &v.geometry {
                if resolve_uri(filename, &urdf_dir, packages).is_err() {
                    missing_visual.push(format!("{} ({})", filename, ul.name));
                }
            }
        }
        let (parent, joint) = if n == 0 {
            (None, None)
        } else {
            let ji = parent_joint[l].expect("non-root has a parent joint");
            let uj = &robot.joints[ji];
            let j = convert_joint(uj, path, new_index[&by_name[uj.parent.link.as_str()]], n)?;
            joints.push(j);
            (
                Some(joints[joints.len() - 1].parent),
                Some(joints.len() - 1),
            )
        };
        links.push(Link {
            name: ul.name.clone(),
            parent,
            joint,
            inertial,
            has_inertial,
            collisions,
            finger: None,
        });
    }
    if !massless.is_empty() {
        warnings.push(format!(
            "{}: links without an inertial are massless: {}",
            path.display(),
            massless.join(", ")
        ));
    }
    if !implausible_links.is_empty() {
        warnings.push(format!(
            "{}: inertias violating the triangle inequality (physically implausible; used as given): {}",
            path.display(),
            implausible_links.join(", ")
        ));
    }
    if !missing_visual.is_empty() {
        warnings.push(format!(
            "{}: visual meshes not found (ignored; collision geometry is used): {}",
            path.display(),
            missing_visual.join(", ")
        ));
    }

    // --- Fingers.
    let finger_descs: Vec<FingerDesc> = if desc.fingers.is_empty() {
        default_fingers(&links, &joints)
    } else {
        desc.fingers.clone()
    };
    if finger_descs.is_empty() {
        return Err(ModelError::Description {
            path: desc_path.clone(),
            element: "finger".into(),
            what: "no finger: no leaf chain of the palm has a moving joint".into(),
        });
    }
    let link_by_name: HashMap<String, usize> = links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.clone(), i))
        .collect();
    let mut tip_owner: HashMap<usize, &str> = HashMap::new();
    let mut fingers = Vec::new();
    let mut q_names = Vec::new();
    let mut q_lower = Vec::new();
    let mut q_upper = Vec::new();
    let mut q_joint = Vec::new();
    let mut coord: Vec<Option<JointCoord>> = vec![None; joints.len()];
    for (fi, fd) in finger_descs.iter().enumerate() {
        let element = format!("finger '{}'.tip_link", fd.name);
        let tip =
            link_by_name
                .get(&fd.tip_link)
                .copied()
                .ok_or_else(|| ModelError::Description {
                    path: desc_path.clone(),
                    element: element.clone(),
                    what: if by_name.contains_key(fd.tip_link.as_str()) {
                        format!(
                            "link '{}' is not below the palm '{}'",
                            fd.tip_link, links[0].name
                        )
                    } else {
                        format!("link '{}' is not in {}", fd.tip_link, path.display())
                    },
                })?;
        if tip == 0 {
            return Err(ModelError::Description {
                path: desc_path.clone(),
                element,
                what: "the tip link is the palm".into(),
            });
        }
        if let Some(other) = tip_owner.insert(tip, fd.name.as_str()) {
            return Err(ModelError::Description {
                path: desc_path.clone(),
                element,
                what: format!(
                    "link '{}' is already the tip of finger '{other}': two fingers cannot share a tip link",
                    fd.tip_link
                ),
            });
        }
        let mut chain = Vec::new();
        let mut k = tip;
        while k != 0 {
            chain.push(k);
            k = links[k].parent.expect("below palm");
        }
        chain.reverse();
        let chain_joints: Vec<usize> = chain
            .iter()
            .map(|&l| links[l].joint.expect("joint"))
            .collect();
        let start = q_names.len();
        for &ji in &chain_joints {
            let j = &joints[ji];
            if j.kind == JointKind::Fixed || coord[ji].is_some() {
                continue;
            }
            if mimic_of(&j.name).is_some() {
                continue;
            }
            coord[ji] = Some(JointCoord::Independent {
                index: q_names.len(),
            });
            q_names.push(j.name.clone());
            q_lower.push(j.lower);
            q_upper.push(j.upper);
            q_joint.push(ji);
        }
        let has_moving = chain_joints
            .iter()
            .any(|&ji| joints[ji].kind != JointKind::Fixed);
        if !has_moving {
            return Err(ModelError::Description {
                path: desc_path.clone(),
                element,
                what: "no moving joint between the palm and this tip".into(),
            });
        }
        for &l in &chain {
            if links[l].finger.is_none() {
                links[l].finger = Some(fi);
            }
        }
        fingers.push(Finger {
            name: fd.name.clone(),
            tip_link: tip,
            p_LT: Vec3::from(fd.tip_point),
            tip_radius: fd.tip_radius,
            links: chain,
            joints: chain_joints,
            q_range: start..q_names.len(),
        });
    }
    // Joints below the palm by name.
    let joint_index: HashMap<String, usize> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.clone(), i))
        .collect();
    // Mimic joints: follow the master chain.
    for ji in 0..joints.len() {
        if joints[ji].kind == JointKind::Fixed {
            coord[ji] = Some(JointCoord::Fixed);
            continue;
        }
        if mimic_of(&joints[ji].name).is_none() {
            continue;
        }
        let (mut mult, mut off) = (1.0, 0.0);
        let mut name = joints[ji].name.clone();
        let mut seen = vec![name.clone()];
        let resolved = loop {
            let Some(m) = mimic_of(&name) else {
                break name;
            };
            let a = m.multiplier.unwrap_or(1.0);
            let b = m.offset.unwrap_or(0.0);
            // pos = a * master + b, composed with what we have so far.
            off += mult * b;
            mult *= a;
            if seen.contains(&m.joint) {
                return Err(ModelError::BadJoint {
                    path: path.to_path_buf(),
                    joint: joints[ji].name.clone(),
                    what: format!("mimic chain loops: {} -> {}", seen.join(" -> "), m.joint),
                });
            }
            seen.push(m.joint.clone());
            name = m.joint.clone();
        };
        let Some(&master) = joint_index.get(&resolved) else {
            return Err(ModelError::BadJoint {
                path: path.to_path_buf(),
                joint: joints[ji].name.clone(),
                what: format!("mimics joint '{resolved}', which is not below the palm"),
            });
        };
        if !(mult.is_finite() && off.is_finite()) {
            return Err(ModelError::BadJoint {
                path: path.to_path_buf(),
                joint: joints[ji].name.clone(),
                what: "mimic multiplier/offset must be finite".into(),
            });
        }
        coord[ji] = Some(match coord[master] {
            Some(JointCoord::Independent { index }) => JointCoord::Mimic {
                index,
                multiplier: mult,
                offset: off,
            },
            _ => JointCoord::Locked {
                value: mult * locked_value(desc, &joints[master]) + off,
            },
        });
    }
    // Moving joints off the finger chains: locked.
    let mut locked = Vec::new();
    for ji in 0..joints.len() {
        if coord[ji].is_none() {
            let v = locked_value(desc, &joints[ji]);
            coord[ji] = Some(JointCoord::Locked { value: v });
            locked.push(format!("{} = {v}", joints[ji].name));
        }
    }
    for name in desc.locked.keys() {
        match joint_index.get(name).copied() {
            None => {
                return Err(ModelError::Description {
                    path: desc_path.clone(),
                    element: format!("locked.{name}"),
                    what: "no such joint below the palm".into(),
                })
            }
            Some(ji) if !matches!(coord[ji], Some(JointCoord::Locked { .. })) => {
                return Err(ModelError::Description {
                    path: desc_path.clone(),
                    element: format!("locked.{name}"),
                    what: "this joint is a finger coordinate (or fixed, or a mimic) and cannot be locked".into(),
                })
            }
            _ => {}
        }
    }
    if !locked.is_empty() {
        warnings.push(format!(
            "{}: moving joints not on any finger chain are held fixed: {}",
            path.display(),
            locked.join(", ")
        ));
    }
    for (j, c) in joints.iter_mut().zip(coord) {
        j.coord = c.expect("every joint classified");
    }

    Ok(Hand {
        name: robot.name.clone(),
        source: path.to_path_buf(),
        links,
        joints,
        fingers,
        q_names,
        q_lower,
        q_upper,
        q_joint,
        warnings,
    })
}

fn locked_value(desc: &HandDesc, j: &Joint) -> f64 {
    let v = desc.locked.get(&j.name).copied().unwrap_or(0.0);
    if j.lower <= j.upper {
        v.clamp(j.lower, j.upper)
    } else {
        v
    }
}

/// Every leaf link whose chain from the palm has a moving joint.
fn default_fingers(links: &[Link], joints: &[Joint]) -> Vec<FingerDesc> {
    let mut has_child = vec![false; links.len()];
    for l in links.iter().skip(1) {
        has_child[l.parent.expect("parent")] = true;
    }
    let mut out = Vec::new();
    for (i, l) in links.iter().enumerate().skip(1) {
        if has_child[i] {
            continue;
        }
        let mut k = i;
        let mut moving = false;
        while k != 0 {
            if joints[links[k].joint.expect("joint")].kind != JointKind::Fixed {
                moving = true;
            }
            k = links[k].parent.expect("parent");
        }
        if moving {
            out.push(FingerDesc {
                name: l.name.clone(),
                tip_link: l.name.clone(),
                tip_point: [0.0; 3],
                tip_radius: 0.0,
            });
        }
    }
    out
}

fn pose(p: &urdf_rs::Pose, path: &Path, owner: &str) -> Result<crate::math::Iso3, ModelError> {
    if !(finite3(&p.xyz.0) && finite3(&p.rpy.0)) {
        return Err(ModelError::BadGeometry {
            path: path.to_path_buf(),
            link: owner.to_string(),
            what: "origin has non-finite values".into(),
        });
    }
    Ok(iso_from_xyz_rpy(p.xyz.0, p.rpy.0))
}

/// The inertial in the link frame, plus a warning when its principal moments
/// are physically implausible (triangle inequality; common in real URDFs and
/// harmless for the dynamics, which only need positive semi-definiteness).
fn convert_inertial(
    ul: &urdf_rs::Link,
    path: &Path,
) -> Result<(Inertial, Option<String>), ModelError> {
    let bad = |what: String| ModelError::BadInertial {
        path: path.to_path_buf(),
        link: ul.name.clone(),
        what,
    };
    let i = &ul.inertial;
    let m = i.mass.value;
    if !m.is_finite() {
        return Err(bad(format!("mass is {m}")));
    }
    if m < 0.0 {
        return Err(bad(format!("negative mass {m} kg")));
    }
    let t = &i.inertia;
    let vals = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(bad("inertia has non-finite entries".into()));
    }
    if !(finite3(&i.origin.xyz.0) && finite3(&i.origin.rpy.0)) {
        return Err(bad("origin has non-finite values".into()));
    }
    let i_o = Mat3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let scale = i_o.abs().max().max(1e-300);
    let eig = i_o.symmetric_eigen().eigenvalues;
    if eig.min() < -1e-9 * scale {
        return Err(bad(format!(
            "inertia tensor is not positive semi-definite (eigenvalues {:.3e}, {:.3e}, {:.3e})",
            eig[0], eig[1], eig[2]
        )));
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-6 * scale;
    let implausible = (a + b < c - tol || a + c < b - tol || b + c < a - tol)
        .then(|| format!("principal moments {a:.3e}, {b:.3e}, {c:.3e} kg m^2"));
    let x = iso_from_xyz_rpy(i.origin.xyz.0, i.origin.rpy.0);
    let r = x.rotation.to_rotation_matrix();
    Ok((
        Inertial {
            mass: m,
            p_LC: x.translation.vector,
            I_C: r.matrix() * i_o * r.matrix().transpose(),
        },
        implausible,
    ))
}

fn convert_geometry(
    g: &urdf_rs::Geometry,
    path: &Path,
    link: &str,
    urdf_dir: &Path,
    packages: &PackagePaths,
) -> Result<GeometryDesc, ModelError> {
    let bad = |what: String| ModelError::BadGeometry {
        path: path.to_path_buf(),
        link: link.to_string(),
        what,
    };
    let pos = |name: &str, v: f64| -> Result<f64, ModelError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(bad(format!("{name} must be > 0 (got {v})")))
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => GeometryDesc::Box {
            size: Vec3::new(
                pos("box size x", size.0[0])?,
                pos("box size y", size.0[1])?,
                pos("box size z", size.0[2])?,
            ),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => GeometryDesc::Cylinder {
            radius: pos("cylinder radius", *radius)?,
            length: pos("cylinder length", *length)?,
        },
        urdf_rs::Geometry::Sphere { radius } => GeometryDesc::Sphere {
            radius: pos("sphere radius", *radius)?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => {
            if !(radius.is_finite() && *radius >= 0.0) {
                return Err(bad(format!("capsule radius must be >= 0 (got {radius})")));
            }
            GeometryDesc::Capsule {
                radius: *radius,
                length: pos("capsule length", *length)?,
            }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale
                .map(|s| Vec3::from(s.0))
                .unwrap_or(Vec3::new(1.0, 1.0, 1.0));
            if scale.iter().any(|v| !v.is_finite() || *v == 0.0) {
                return Err(bad(format!(
                    "mesh '{filename}': scale must be finite and non-zero"
                )));
            }
            let p = resolve_uri(filename, urdf_dir, packages).map_err(|tried| {
                ModelError::MeshNotFound {
                    path: path.to_path_buf(),
                    link: link.to_string(),
                    uri: filename.clone(),
                    tried,
                }
            })?;
            if std::fs::metadata(&p).is_ok_and(|m| m.len() == 0) {
                return Err(bad(format!(
                    "collision mesh '{filename}' ({}) is an empty file",
                    p.display()
                )));
            }
            GeometryDesc::Mesh {
                path: p,
                uri: filename.clone(),
                scale,
            }
        }
    })
}

fn convert_joint(
    uj: &urdf_rs::Joint,
    path: &Path,
    parent: usize,
    child: usize,
) -> Result<Joint, ModelError> {
    let bad = |what: String| ModelError::BadJoint {
        path: path.to_path_buf(),
        joint: uj.name.clone(),
        what,
    };
    let kind = match uj.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        ref other => {
            return Err(bad(format!(
                "joint type {other:?} is not supported (revolute, continuous, prismatic, fixed)"
            )))
        }
    };
    if !(finite3(&uj.origin.xyz.0) && finite3(&uj.origin.rpy.0)) {
        return Err(bad("origin has non-finite values".into()));
    }
    let axis = Vec3::from(uj.axis.xyz.0);
    let axis = if kind == JointKind::Fixed {
        if axis.norm() > 0.0 && axis.iter().all(|v| v.is_finite()) {
            axis.normalize()
        } else {
            Vec3::x()
        }
    } else {
        let n = axis.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(bad(format!(
                "axis {:?} is zero or not finite",
                uj.axis.xyz.0
            )));
        }
        axis / n
    };
    let (lower, upper) = match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        JointKind::Fixed => (0.0, 0.0),
        _ => {
            let (lo, hi) = (uj.limit.lower, uj.limit.upper);
            if lo.is_nan() || hi.is_nan() {
                return Err(bad("limit is NaN".into()));
            }
            if lo > hi {
                return Err(bad(format!("lower limit {lo} > upper limit {hi}")));
            }
            (lo, hi)
        }
    };
    Ok(Joint {
        name: uj.name.clone(),
        kind,
        parent,
        child,
        X_PJ: iso_from_xyz_rpy(uj.origin.xyz.0, uj.origin.rpy.0),
        axis,
        lower,
        upper,
        effort: uj.limit.effort,
        coord: JointCoord::Fixed,
    })
}
