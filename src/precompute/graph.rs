//! The texel graph of a level: undirected, CSR, neighbour lists sorted ascending, no self-loops.
//!
//! Level 0: texels i and j are adjacent when either reads the other with positive weight in a
//! valid (not replaced) level-0 tap, i.e. when they are within one geodesic texel step on the
//! surface, whatever their UV charts. Level l+1: two groups are adjacent when any of their
//! members are adjacent at level l.

use rayon::prelude::*;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Graph {
    pub offsets: Vec<u32>,
    pub neighbours: Vec<u32>,
}

impl Graph {
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn row(&self, i: usize) -> &[u32] {
        &self.neighbours[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
    pub fn adjacent(&self, i: u32, j: u32) -> bool {
        self.row(i as usize).binary_search(&j).is_ok()
    }
    /// Undirected edges.
    pub fn edges(&self) -> usize {
        self.neighbours.len() / 2
    }

    /// The symmetric closure of directed rows: `row(i, out)` appends row i's targets (any
    /// order, duplicates and self-loops allowed). Rows are built in parallel chunks.
    pub fn symmetric(n: usize, row: impl Fn(usize, &mut Vec<u32>) + Sync) -> Graph {
        const CHUNK: usize = 4096;
        // Forward rows: sorted, deduplicated, no self-loops.
        let parts: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut lens = Vec::with_capacity(CHUNK);
                let mut data = Vec::with_capacity(CHUNK * 10);
                let mut r = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    r.clear();
                    row(i, &mut r);
                    r.sort_unstable();
                    r.dedup();
                    let before = data.len();
                    data.extend(r.iter().copied().filter(|&j| j as usize != i));
                    lens.push((data.len() - before) as u32);
                }
                (lens, data)
            })
            .collect();
        let (foff, fdata) = concat(parts, n);
        let fwd = |i: usize| &fdata[foff[i] as usize..foff[i + 1] as usize];
        // Reverse edges by counting sort (rows visited in order, so reverse rows come out sorted).
        let (roff, rev) = crate::csr::by_row(n, (0..n).flat_map(|i| fwd(i).iter().map(move |&j| (j, i as u32))));
        // Merge forward and reverse rows, in parallel chunks concatenated in order.
        let parts: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut lens = Vec::with_capacity(CHUNK);
                let mut data = Vec::with_capacity(CHUNK * 12);
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let (f, b) = (fwd(i), &rev[roff[i] as usize..roff[i + 1] as usize]);
                    let start = data.len();
                    let (mut x, mut y) = (0, 0);
                    while x < f.len() || y < b.len() {
                        let v = if y >= b.len() || (x < f.len() && f[x] <= b[y]) {
                            x += 1;
                            f[x - 1]
                        } else {
                            y += 1;
                            b[y - 1]
                        };
                        if data.len() == start || data.last() != Some(&v) {
                            data.push(v);
                        }
                    }
                    lens.push((data.len() - start) as u32);
                }
                (lens, data)
            })
            .collect();
        let (offsets, neighbours) = concat(parts, n);
        Graph { offsets, neighbours }
    }

    fn from_rows(rows: &[Vec<u32>]) -> Graph {
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0u32);
        let mut neighbours = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        for r in rows {
            neighbours.extend_from_slice(r);
            offsets.push(neighbours.len() as u32);
        }
        Graph { offsets, neighbours }
    }

    /// The graph of the next level: groups adjacent when any members are.
    pub fn contract(&self, group_offsets: &[u32], members: &[u32], group_of: &[u32]) -> Graph {
        let groups = group_offsets.len() - 1;
        let rows: Vec<Vec<u32>> = (0..groups)
            .into_par_iter()
            .map(|g| {
                let mut r: Vec<u32> = members[group_offsets[g] as usize..group_offsets[g + 1] as usize]
                    .iter()
                    .flat_map(|&m| self.row(m as usize).iter().map(|&j| group_of[j as usize]))
                    .filter(|&h| h as usize != g)
                    .collect();
                r.sort_unstable();
                r.dedup();
                r
            })
            .collect();
        Graph::from_rows(&rows)
    }
}

/// Concatenate per-chunk (row lengths, data) into CSR.
fn concat(parts: Vec<(Vec<u32>, Vec<u32>)>, n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let mut data = Vec::with_capacity(parts.iter().map(|p| p.1.len()).sum());
    for (lens, d) in parts {
        for l in lens {
            offsets.push(offsets.last().unwrap() + l);
        }
        data.extend_from_slice(&d);
    }
    (offsets, data)
}
