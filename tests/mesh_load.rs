//! Loading and cleaning: OBJ and glTF/GLB input, the weld rule, dropped faces, bad input.

use glam::{DVec2, DVec3};
use std::path::{Path, PathBuf};
use surftex::mesh::{self, export, Format, Mesh};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes")
}

fn parse_obj(text: &str) -> surftex::Result<(Mesh, mesh::LoadReport)> {
    mesh::parse_bytes(text.as_bytes(), Path::new("test.obj"), Format::Obj, None)
}

#[test]
fn teapot_counts() {
    let (m, r) = mesh::load_with_report(&assets().join("teapot.obj")).unwrap();
    assert_eq!(m.triangles.len(), 6320);
    assert_eq!(r.input_faces, 6320);
    assert_eq!(r.faces, 6320);
    assert_eq!(r.vertices + r.welded_vertices + r.unreferenced_vertices, r.input_vertices);
    assert_eq!(m.positions.len(), r.vertices);
    assert!(!m.has_uvs());
}

#[test]
fn spot_keeps_its_uvs_per_corner() {
    let (m, r) = mesh::load_with_report(&assets().join("spot.obj")).unwrap();
    assert!(r.has_uvs && m.has_uvs());
    assert_eq!(m.triangles.len(), 5856);
    // Seams: more UV entries than welded positions.
    assert!(m.uvs.len() > m.positions.len(), "{} uvs for {} positions", m.uvs.len(), m.positions.len());
    // Spot's own layout is kept as authored, including the few corners just outside [0,1]².
    let inside = m.uvs.iter().filter(|t| (0.0..=1.0).contains(&t.x) && (0.0..=1.0).contains(&t.y)).count();
    assert!(inside > m.uvs.len() * 99 / 100 && inside < m.uvs.len());
}

#[test]
fn polygons_are_triangulated_and_vt_kept() {
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 1\nf 1/1 2/2 3/3 5/5 4/4\n";
    let (m, r) = parse_obj(obj).unwrap();
    assert_eq!(m.triangles.len(), 3);
    assert_eq!(r.faces, 3);
    assert!(m.has_uvs());
    // The uv of each corner follows its position.
    for f in 0..3 {
        for (p, t) in m.corners(f).into_iter().zip(m.uv_corners(f)) {
            let expect = if p == DVec3::new(0.5, 1.5, 0.0) { DVec2::new(0.5, 1.0) } else { p.truncate() };
            assert_eq!(t, expect);
        }
    }
}

#[test]
fn weld_rule_exact_positions_and_signed_zero() {
    // Two objects sharing an edge through duplicated vertices (one written as -0).
    let obj = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv -0 0 0\nv 1 0 0\nv 1 1 0\nf 4 6 5\nv 1 0 1e-300\nf 3 7 6\n";
    let (m, r) = parse_obj(obj).unwrap();
    // (1, 0, 1e-300) is a different point: not welded despite being within any tolerance.
    // (tobj gives each object its own copy of the positions it refers to.)
    assert_eq!(m.positions.len(), 5);
    assert_eq!(r.welded_vertices, r.input_vertices - 5);
    let topo = m.topology();
    // Faces 0 and 1 are joined by welding; face 2 only shares vertices, not an edge.
    assert_eq!(topo.face_component[0], topo.face_component[1]);
    assert_eq!(topo.components, 2);
    let across = topo.links[0].iter().filter(|l| l.across().is_some()).count();
    assert_eq!(across, 1);
}

#[test]
fn degenerate_zero_area_and_unreferenced_dropped() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nv 9 9 9\nv 0 0 0\n\
               f 1 2 3\nf 1 2 6\nf 1 2 4\nf 1 1 2\n";
    let (m, r) = parse_obj(obj).unwrap();
    // f 1 2 6 welds to (1 2 1): degenerate; f 1 2 1 likewise; f 1 2 4 is collinear: zero area.
    assert_eq!(r.degenerate_faces, 2);
    assert_eq!(r.zero_area_faces, 1);
    assert_eq!(r.faces, 1);
    // Vertex 4 (only in the dropped collinear face) is unreferenced; vertex 5 (in no face)
    // never reaches the cleaner: tobj keeps only the positions faces refer to.
    assert_eq!(r.input_vertices, 5);
    assert_eq!(r.unreferenced_vertices, 1);
    assert_eq!(m.positions.len(), 3);
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
}

#[test]
fn zero_area_test_is_scale_free() {
    // A valid but tiny triangle (1e-100 across) is kept; a sliver of relative height 1e-14 is not.
    let obj = "v 0 0 0\nv 1e-100 0 0\nv 0 1e-100 0\nf 1 2 3\nv 0 0 1\nv 1 0 1\nv 0.5 1e-14 1\nf 4 5 6\n";
    let (_, r) = parse_obj(obj).unwrap();
    assert_eq!(r.faces, 1);
    assert_eq!(r.zero_area_faces, 1);
}

#[test]
fn bad_obj_input_is_refused_with_the_path() {
    for (text, needle) in [
        ("", "empty"),
        ("   \n\n", "empty"),
        ("v 0 0 0\nv 1 0 0\n", "no triangles"),
        ("v 0 0 0\nv 1 0 0\nv 1 0 0\nf 1 2 3\n", "no triangles left"),
        ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite"),
        ("v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", ""),
    ] {
        let e = parse_obj(text).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{text:?}");
        let msg = e.to_string();
        assert!(msg.starts_with("test.obj: "), "{msg}");
        assert!(msg.contains(needle), "{text:?} gave {msg}");
    }
}

#[test]
fn missing_file_is_an_input_error() {
    let e = mesh::load(Path::new("/nonexistent/dir/mesh.obj")).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("/nonexistent/dir/mesh.obj"));
}

fn tri_mesh() -> Mesh {
    // A square pyramid without its base: 4 faces, one boundary loop of 4 edges.
    Mesh {
        positions: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.5, 0.5, 0.7),
        ],
        triangles: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
        uvs: vec![
            DVec2::new(0.1, 0.1),
            DVec2::new(0.9, 0.1),
            DVec2::new(0.9, 0.9),
            DVec2::new(0.1, 0.9),
            DVec2::new(0.5, 0.5),
            DVec2::new(0.3, 0.123456789012345),
        ],
        uv_triangles: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 5]],
    }
}

#[test]
fn glb_round_trip_flips_v_back_and_rewelds() {
    let m = tri_mesh();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.glb");
    export::write_glb(&p, &m, None).unwrap();
    let (back, r) = mesh::load_with_report(&p).unwrap();
    assert_eq!(back.triangles.len(), 4);
    // The GLB splits position 4 in two vertices (two UVs); loading welds it again.
    assert_eq!(back.positions.len(), 5);
    assert_eq!(r.welded_vertices, 1);
    assert!(back.has_uvs());
    for f in 0..4 {
        for (a, b) in m.corners(f).into_iter().zip(back.corners(f)) {
            assert!((a - b).abs().max_element() < 1e-6);
        }
        for (ta, tb) in m.uv_corners(f).into_iter().zip(back.uv_corners(f)) {
            assert!((ta - tb).abs().max_element() < 1e-6, "{ta} vs {tb}");
        }
    }
    assert_eq!(back.topology().boundary_loops.len(), 1);
}

/// A GLB from a JSON document and a binary chunk.
fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while b.len() % 4 != 0 {
        b.push(0);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + j.len() + 8 + b.len()) as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&b);
    out
}

fn one_triangle_bin() -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    bin
}

fn doc(nodes: serde_json::Value, roots: serde_json::Value, mode: u32) -> serde_json::Value {
    serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": mode}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36}]
    })
}

#[test]
fn gltf_node_transforms_are_applied_and_mirrors_keep_winding() {
    // Parent translates by (10, 0, 0); child A is the mesh itself, child B mirrors x.
    let nodes = serde_json::json!([
        {"translation": [10.0, 0.0, 0.0], "children": [1, 2]},
        {"mesh": 0},
        {"mesh": 0, "scale": [-1.0, 1.0, 1.0], "translation": [0.0, 0.0, 5.0]}
    ]);
    let bytes = glb(&doc(nodes, serde_json::json!([0]), 4), &one_triangle_bin());
    let (m, _) = mesh::parse_bytes(&bytes, Path::new("t.glb"), Format::Gltf, None).unwrap();
    assert_eq!(m.triangles.len(), 2);
    let xs: Vec<f64> = m.positions.iter().map(|p| p.x).collect();
    assert!(xs.contains(&10.0) && xs.contains(&11.0) && xs.contains(&9.0), "{xs:?}");
    // Both normals still point along +z: the mirrored instance had its winding flipped back.
    for f in 0..2 {
        assert!(m.face_normal_raw(f).z > 0.0, "face {f}");
    }
}

#[test]
fn gltf_strips_fans_and_no_triangles() {
    let one = serde_json::json!([{"mesh": 0}]);
    for mode in [5u32, 6] {
        let bytes = glb(&doc(one.clone(), serde_json::json!([0]), mode), &one_triangle_bin());
        let (m, _) = mesh::parse_bytes(&bytes, Path::new("t.glb"), Format::Gltf, None).unwrap();
        assert_eq!(m.triangles.len(), 1, "mode {mode}");
    }
    for mode in [0u32, 1, 3] {
        let bytes = glb(&doc(one.clone(), serde_json::json!([0]), mode), &one_triangle_bin());
        let e = mesh::parse_bytes(&bytes, Path::new("t.glb"), Format::Gltf, None).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("no triangle primitives"), "{e}");
    }
}

#[test]
fn gltf_nan_positions_are_refused() {
    let mut bin = one_triangle_bin();
    bin[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
    let bytes = glb(&doc(serde_json::json!([{"mesh": 0}]), serde_json::json!([0]), 4), &bin);
    let e = mesh::parse_bytes(&bytes, Path::new("t.glb"), Format::Gltf, None).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
}

#[test]
fn format_detection() {
    assert_eq!(Format::detect(Path::new("a.GLB"), b""), Format::Gltf);
    assert_eq!(Format::detect(Path::new("a.obj"), b"glTF"), Format::Obj);
    assert_eq!(Format::detect(Path::new("a.mesh"), b"glTF...."), Format::Gltf);
    assert_eq!(Format::detect(Path::new("a"), b"  {\"asset\":1}"), Format::Gltf);
    assert_eq!(Format::detect(Path::new("a"), b"v 1 2 3"), Format::Obj);
}
