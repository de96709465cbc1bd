//! A minimal binary glTF 2.0 (.glb) writer for scenes of coloured triangle
//! meshes (Khronos glTF 2.0 specification, "GLB File Format"): one node and
//! one mesh (one indexed triangle primitive, float32 positions, uint32
//! indices) per [`SceneMesh`], one material per name of
//! [`crate::render::MATERIALS`], one glTF scene per group of meshes.

use crate::render::{SceneMesh, MATERIALS};
use serde_json::{json, Value};

const GLB_MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const TRIANGLES: u32 = 4;

/// The .glb bytes of `scenes` (name, meshes); `default` is the scene shown
/// first; `note` goes into `asset.extras.title`.
pub fn glb(scenes: &[(String, Vec<SceneMesh>)], default: usize, note: &str) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut meshes: Vec<Value> = Vec::new();
    let mut nodes: Vec<Value> = Vec::new();
    let mut gscenes: Vec<Value> = Vec::new();
    let materials: Vec<Value> = MATERIALS
        .iter()
        .map(|(name, c, a)| {
            let mut m = json!({
                "name": name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [c[0], c[1], c[2], a],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8
                },
                "doubleSided": true
            });
            if *a < 1.0 {
                m["alphaMode"] = json!("BLEND");
            }
            m
        })
        .collect();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let off = bin.len();
        bin.extend_from_slice(bytes);
        views.push(json!({
            "buffer": 0,
            "byteOffset": off,
            "byteLength": bytes.len(),
            "target": target
        }));
        views.len() - 1
    };
    for (name, ms) in scenes {
        let mut roots = Vec::new();
        for m in ms {
            if m.vertices.is_empty() || m.triangles.is_empty() {
                continue;
            }
            let mut pos = Vec::with_capacity(12 * m.vertices.len());
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for v in &m.vertices {
                for k in 0..3 {
                    let x = v[k] as f32;
                    lo[k] = lo[k].min(x);
                    hi[k] = hi[k].max(x);
                    pos.extend_from_slice(&x.to_le_bytes());
                }
            }
            let mut idx = Vec::with_capacity(12 * m.triangles.len());
            for t in &m.triangles {
                for i in t {
                    idx.extend_from_slice(&i.to_le_bytes());
                }
            }
            let pv = push_view(&mut bin, &pos, ARRAY_BUFFER);
            accessors.push(json!({
                "bufferView": pv,
                "componentType": FLOAT,
                "count": m.vertices.len(),
                "type": "VEC3",
                "min": lo,
                "max": hi
            }));
            let pa = accessors.len() - 1;
            let iv = push_view(&mut bin, &idx, ELEMENT_ARRAY_BUFFER);
            accessors.push(json!({
                "bufferView": iv,
                "componentType": UNSIGNED_INT,
                "count": 3 * m.triangles.len(),
                "type": "SCALAR"
            }));
            let ia = accessors.len() - 1;
            let mat = MATERIALS
                .iter()
                .position(|x| x.0 == m.material)
                .unwrap_or(0);
            meshes.push(json!({
                "name": m.name,
                "primitives": [{
                    "attributes": {"POSITION": pa},
                    "indices": ia,
                    "material": mat,
                    "mode": TRIANGLES
                }]
            }));
            nodes.push(json!({"name": m.name, "mesh": meshes.len() - 1}));
            roots.push(nodes.len() - 1);
        }
        gscenes.push(json!({"name": name, "nodes": roots}));
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut doc = json!({
        "asset": {
            "version": "2.0",
            "generator": format!("graspsynth {}", env!("CARGO_PKG_VERSION")),
            "extras": {"title": note}
        },
        "scene": default.min(gscenes.len().saturating_sub(1)),
        "scenes": gscenes,
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
    });
    if !bin.is_empty() {
        doc["buffers"] = json!([{"byteLength": bin.len()}]);
    }
    let mut js = serde_json::to_vec(&doc).expect("JSON of a scene");
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&js);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    out
}

/// Parse a .glb: its JSON and binary chunk (for tests and `view`).
pub fn parse_glb(bytes: &[u8]) -> Option<(Value, Vec<u8>)> {
    let u = |o: usize| -> Option<u32> {
        Some(u32::from_le_bytes(bytes.get(o..o + 4)?.try_into().ok()?))
    };
    if u(0)? != GLB_MAGIC || u(4)? != 2 || u(8)? as usize != bytes.len() {
        return None;
    }
    let jl = u(12)? as usize;
    if u(16)? != CHUNK_JSON {
        return None;
    }
    let js: Value = serde_json::from_slice(bytes.get(20..20 + jl)?).ok()?;
    let rest = 20 + jl;
    let bin = if rest < bytes.len() {
        let bl = u(rest)? as usize;
        if u(rest + 4)? != CHUNK_BIN {
            return None;
        }
        bytes.get(rest + 8..rest + 8 + bl)?.to_vec()
    } else {
        Vec::new()
    };
    Some((js, bin))
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::math::Vec3;

    #[test]
    fn glb_layout_round_trips() {
        let m = SceneMesh {
            name: "tri".into(),
            material: "object",
            vertices: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.5),
            ],
            triangles: vec![[0, 1, 2]],
        };
        let b = glb(&[("pose_0".into(), vec![m])], 0, "t");
        assert_eq!(b.len() % 4, 0);
        let (js, bin) = parse_glb(&b).expect("valid glb");
        assert_eq!(js["asset"]["version"], "2.0");
        assert_eq!(js["accessors"][0]["count"], 3);
        assert_eq!(js["accessors"][0]["max"][1], 2.0);
        assert_eq!(js["accessors"][1]["count"], 3);
        assert_eq!(
            js["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
            bin.len()
        );
        // Positions read back from the binary chunk.
        let off = js["bufferViews"][0]["byteOffset"].as_u64().unwrap() as usize;
        let y2 = f32::from_le_bytes(bin[off + 28..off + 32].try_into().unwrap());
        assert_eq!(y2, 2.0);
        let m = &js["materials"][js["meshes"][0]["primitives"][0]["material"]
            .as_u64()
            .unwrap() as usize];
        assert_eq!(m["name"], "object");
        assert_eq!(m["alphaMode"], "BLEND");
    }
}
