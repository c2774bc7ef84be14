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

    /// The symmetric closure of directed rows (each row: any order, duplicates and self-loops
    /// allowed).
    pub fn symmetric(rows: Vec<Vec<u32>>) -> Graph {
        let n = rows.len();
        // Forward CSR (sorted, deduplicated, no self-loops).
        let rows: Vec<Vec<u32>> = rows
            .into_par_iter()
            .enumerate()
            .map(|(i, mut r)| {
                r.sort_unstable();
                r.dedup();
                r.retain(|&j| j as usize != i);
                r
            })
            .collect();
        // Reverse edges by counting sort (rows are visited in order, so reverse rows come out
        // sorted).
        let mut roff = vec![0u32; n + 1];
        for r in &rows {
            for &j in r {
                roff[j as usize + 1] += 1;
            }
        }
        for i in 0..n {
            roff[i + 1] += roff[i];
        }
        let mut fill = roff[..n].to_vec();
        let mut rev = vec![0u32; roff[n] as usize];
        for (i, r) in rows.iter().enumerate() {
            for &j in r {
                rev[fill[j as usize] as usize] = i as u32;
                fill[j as usize] += 1;
            }
        }
        let merged: Vec<Vec<u32>> = rows
            .into_par_iter()
            .enumerate()
            .map(|(i, f)| {
                let b = &rev[roff[i] as usize..roff[i + 1] as usize];
                let mut m = Vec::with_capacity(f.len() + b.len());
                let (mut x, mut y) = (0, 0);
                while x < f.len() || y < b.len() {
                    let v = if y >= b.len() || (x < f.len() && f[x] <= b[y]) {
                        x += 1;
                        f[x - 1]
                    } else {
                        y += 1;
                        b[y - 1]
                    };
                    if m.last() != Some(&v) {
                        m.push(v);
                    }
                }
                m
            })
            .collect();
        Graph::from_rows(&merged)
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
