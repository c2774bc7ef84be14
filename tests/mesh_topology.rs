//! Welded topology of real meshes, checked against an independent edge count.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use surftex::mesh::{self, Mesh};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes")
}

/// Faces per undirected edge, counted the plain way.
fn edge_faces(m: &Mesh) -> HashMap<(u32, u32), usize> {
    let mut e = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *e.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    e
}

/// Every loop is a closed cycle of boundary edges, each boundary edge in exactly one loop.
fn check_loops(m: &Mesh, topo: &mesh::Topology) {
    let counts = edge_faces(m);
    let boundary: usize = counts.values().filter(|&&c| c == 1).count();
    assert_eq!(topo.boundary_edge_count(), boundary);
    let mut seen = HashMap::new();
    for l in &topo.boundary_loops {
        for i in 0..l.len() {
            let (a, b) = (l[i], l[(i + 1) % l.len()]);
            assert_eq!(counts.get(&(a.min(b), a.max(b))), Some(&1), "loop edge {a}-{b} is not a boundary edge");
            assert!(seen.insert((a.min(b), a.max(b)), ()).is_none(), "edge in two loops");
        }
    }
    assert_eq!(seen.len(), boundary);
}

#[test]
fn bunny_holes_are_boundary_loops() {
    let m = mesh::load(&assets().join("stanford-bunny.obj")).unwrap();
    let topo = m.topology();
    check_loops(&m, &topo);
    // The scan's holes in the base: several loops, no non-manifold edge, one body.
    assert!(topo.boundary_loops.len() >= 2, "{} loops", topo.boundary_loops.len());
    assert!(topo.non_manifold_edges.is_empty());
    assert_eq!(topo.components, 1);
    // Euler characteristic V − E + F = 2 − 2g − b for a connected orientable surface.
    let e = edge_faces(&m).len() as i64;
    let chi = m.positions.len() as i64 - e + m.triangles.len() as i64;
    assert_eq!(chi, 2 - topo.boundary_loops.len() as i64, "genus 0 with one boundary per hole");
}

#[test]
fn teapot_has_four_bodies() {
    let m = mesh::load(&assets().join("teapot.obj")).unwrap();
    let topo = m.topology();
    assert_eq!(topo.components, 4);
    check_loops(&m, &topo);
    assert!(!topo.boundary_loops.is_empty(), "the teapot's bodies are open");
    // Face components are consistent with manifold links.
    for (f, links) in topo.links.iter().enumerate() {
        for l in links {
            if let Some((g, _)) = l.across() {
                assert_eq!(topo.face_component[f], topo.face_component[g as usize]);
            }
        }
    }
}

#[test]
fn suzanne_non_manifold_edges_are_found() {
    let m = mesh::load(&assets().join("suzanne.obj")).unwrap();
    let topo = m.topology();
    let counts = edge_faces(&m);
    let mut expect: Vec<[u32; 2]> = counts.iter().filter(|(_, &c)| c > 2).map(|(&(a, b), _)| [a, b]).collect();
    expect.sort();
    let mut got = topo.non_manifold_edges.clone();
    got.sort();
    assert_eq!(got, expect);
    assert!(!got.is_empty(), "suzanne is non-manifold");
    // A non-manifold edge is marked as such on every face around it.
    for (f, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let c = counts[&(a.min(b), a.max(b))];
            assert_eq!(topo.links[f][k].is_non_manifold(), c > 2);
            assert_eq!(topo.links[f][k].is_boundary(), c == 1);
        }
    }
    assert_eq!(topo.components, 4, "suzanne's 4 bodies");
}
