//! Welded topology: which faces meet at which edge, where the boundary loops are, which edges
//! are non-manifold. Built in O(F log F) from the triangle list alone.
//!
//! An edge of face `f` is numbered `e` for the corners `(e, (e+1)%3)`. Its [`EdgeLink`] says
//! what lies across it: another (face, edge), the boundary, or a non-manifold fan (three or more
//! faces on one edge), where a surface walk must stop because "the other side" is ambiguous.

/// What lies across one edge of a face. Encoded in a `u32` so tables stay POD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EdgeLink(pub u32);

impl EdgeLink {
    pub const BOUNDARY: EdgeLink = EdgeLink(u32::MAX);
    pub const NON_MANIFOLD: EdgeLink = EdgeLink(u32::MAX - 1);

    pub fn to(face: u32, edge: u32) -> EdgeLink {
        EdgeLink(face * 3 + edge)
    }
    /// The (face, edge) across, if the edge is interior and manifold.
    pub fn across(self) -> Option<(u32, u32)> {
        if self.0 >= u32::MAX - 1 {
            None
        } else {
            Some((self.0 / 3, self.0 % 3))
        }
    }
    pub fn is_boundary(self) -> bool {
        self == EdgeLink::BOUNDARY
    }
    pub fn is_non_manifold(self) -> bool {
        self == EdgeLink::NON_MANIFOLD
    }
}

/// Edge adjacency and the derived global structure of a triangle mesh.
#[derive(Clone, Debug, Default)]
pub struct Topology {
    /// Per face, per edge: what lies across it.
    pub links: Vec<[EdgeLink; 3]>,
    /// Boundary loops as vertex cycles (each edge used by exactly one face, walked in the
    /// faces' winding). Open chains (at non-manifold vertices) are listed too.
    pub boundary_loops: Vec<Vec<u32>>,
    /// Edges shared by three or more faces, as sorted vertex pairs.
    pub non_manifold_edges: Vec<[u32; 2]>,
    /// Connected component (through manifold edges) of each face.
    pub face_component: Vec<u32>,
    /// Number of connected components.
    pub components: usize,
}

impl Topology {
    pub fn build(vertex_count: usize, triangles: &[[u32; 3]]) -> Topology {
        // Sort all directed half-edges by their undirected key; runs of equal keys are edges.
        let mut half: Vec<(u32, u32, u32)> = Vec::with_capacity(triangles.len() * 3);
        for (f, t) in triangles.iter().enumerate() {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                if a == b {
                    continue;
                }
                let key_lo = a.min(b);
                let key_hi = a.max(b);
                half.push((key_lo, key_hi, (f * 3 + e) as u32));
            }
        }
        half.sort_unstable();
        let mut links = vec![[EdgeLink::BOUNDARY; 3]; triangles.len()];
        let mut non_manifold_edges = Vec::new();
        let mut boundary_half = Vec::new();
        let mut i = 0;
        while i < half.len() {
            let mut j = i + 1;
            while j < half.len() && half[j].0 == half[i].0 && half[j].1 == half[i].1 {
                j += 1;
            }
            match j - i {
                1 => boundary_half.push(half[i].2),
                2 => {
                    let (h0, h1) = (half[i].2, half[i + 1].2);
                    links[(h0 / 3) as usize][(h0 % 3) as usize] = EdgeLink(h1);
                    links[(h1 / 3) as usize][(h1 % 3) as usize] = EdgeLink(h0);
                }
                _ => {
                    non_manifold_edges.push([half[i].0, half[i].1]);
                    for h in &half[i..j] {
                        links[(h.2 / 3) as usize][(h.2 % 3) as usize] = EdgeLink::NON_MANIFOLD;
                    }
                }
            }
            i = j;
        }
        let boundary_loops = boundary_loops(vertex_count, triangles, &boundary_half);
        let (face_component, components) = components(&links);
        Topology { links, boundary_loops, non_manifold_edges, face_component, components }
    }

    /// Number of boundary edges.
    pub fn boundary_edge_count(&self) -> usize {
        self.boundary_loops.iter().map(|l| l.len()).sum()
    }
}

/// Chain boundary half-edges (a→b) into loops by following b's outgoing boundary half-edge.
fn boundary_loops(vertex_count: usize, triangles: &[[u32; 3]], boundary_half: &[u32]) -> Vec<Vec<u32>> {
    let edge = |h: u32| {
        let t = triangles[(h / 3) as usize];
        let e = (h % 3) as usize;
        (t[e], t[(e + 1) % 3])
    };
    // Outgoing boundary half-edges per start vertex (CSR, deterministic order).
    let (start, out) = crate::csr::by_row(vertex_count, boundary_half.iter().map(|&h| (edge(h).0, h)));
    let mut used = vec![false; boundary_half.len()];
    let mut next_unused = start.clone();
    let mut take = |v: u32, used: &mut Vec<bool>| -> Option<u32> {
        let v = v as usize;
        while next_unused[v] < start[v + 1] {
            let k = next_unused[v] as usize;
            next_unused[v] += 1;
            if !used[k] {
                used[k] = true;
                return Some(out[k]);
            }
        }
        None
    };
    let mut loops = Vec::new();
    for k in 0..out.len() {
        if used[k] {
            continue;
        }
        used[k] = true;
        let (a, mut b) = edge(out[k]);
        let mut cycle = vec![a];
        while b != a {
            cycle.push(b);
            match take(b, &mut used) {
                Some(h) => b = edge(h).1,
                None => break, // open chain (non-manifold vertex or inconsistent winding)
            }
        }
        loops.push(cycle);
    }
    loops
}

/// Connected components of faces through manifold edges.
fn components(links: &[[EdgeLink; 3]]) -> (Vec<u32>, usize) {
    let mut sets = super::disjoint::DisjointSets::new(links.len());
    for (f, l) in links.iter().enumerate() {
        for link in l {
            if let Some((g, _)) = link.across() {
                sets.union(f as u32, g);
            }
        }
    }
    sets.labels()
}
