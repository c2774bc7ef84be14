//! Pooling groups from level l to l+1.
//!
//! Items of level l are binned into a voxel grid of cell 2^(l+1)·s (origin: the mesh's bounding
//! box minimum) by their representative point; inside one voxel, the connected components of
//! the level-l graph restricted to the voxel's items are the groups. Groups are numbered by
//! their lowest member, so the numbering does not depend on thread count.
//!
//! The representative of a group is a graph centre found by two breadth-first searches inside
//! the group (from the lowest member to a farthest item a, from a to a farthest item b; the
//! middle of the a–b path), linear in the group's size. On a tree this is exactly the item of
//! minimum eccentricity; in general it is within one hop of half the diameter, which is what
//! the reference's cubic Floyd–Warshall buys. Ties: first found in BFS order over sorted
//! neighbour lists.

use super::graph::Graph;
use glam::DVec3;
use rayon::prelude::*;
use std::collections::VecDeque;

pub struct Groups {
    /// Group of each level-l item.
    pub group_of: Vec<u32>,
    /// CSR over groups of their members (ascending).
    pub offsets: Vec<u32>,
    pub members: Vec<u32>,
    /// The level-l item chosen as each group's representative.
    pub centre_item: Vec<u32>,
}

/// Group level-l items with points `pos` (one per item) and graph `g` into voxels of size `cell`.
pub fn group(g: &Graph, pos: &[DVec3], origin: DVec3, cell: f64) -> Groups {
    let n = g.len();
    let voxel: Vec<[i64; 3]> = pos
        .par_iter()
        .map(|p| {
            let q = (*p - origin) / cell;
            [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
        })
        .collect();
    let mut group_of = vec![u32::MAX; n];
    let mut offsets = vec![0u32];
    let mut members = Vec::with_capacity(n);
    let mut queue = VecDeque::new();
    for i in 0..n {
        if group_of[i] != u32::MAX {
            continue;
        }
        let gid = (offsets.len() - 1) as u32;
        let start = members.len();
        group_of[i] = gid;
        queue.push_back(i as u32);
        while let Some(a) = queue.pop_front() {
            members.push(a);
            for &b in g.row(a as usize) {
                if group_of[b as usize] == u32::MAX && voxel[b as usize] == voxel[i] {
                    group_of[b as usize] = gid;
                    queue.push_back(b);
                }
            }
        }
        members[start..].sort_unstable();
        offsets.push(members.len() as u32);
    }
    // Position of each item in its group's member list, for group-local BFS arrays.
    let mut local = vec![0u32; n];
    for gi in 0..offsets.len() - 1 {
        for (k, &m) in members[offsets[gi] as usize..offsets[gi + 1] as usize].iter().enumerate() {
            local[m as usize] = k as u32;
        }
    }
    let centre_item: Vec<u32> = (0..offsets.len() - 1)
        .into_par_iter()
        .map(|gi| {
            let mem = &members[offsets[gi] as usize..offsets[gi + 1] as usize];
            centre(g, mem, &local, &group_of, gi as u32)
        })
        .collect();
    Groups { group_of, offsets, members, centre_item }
}

fn bfs(g: &Graph, mem: &[u32], local: &[u32], group_of: &[u32], gid: u32, from: u32, dist: &mut [u32], parent: &mut [u32]) -> u32 {
    dist.fill(u32::MAX);
    let mut q = VecDeque::with_capacity(mem.len());
    dist[local[from as usize] as usize] = 0;
    parent[local[from as usize] as usize] = from;
    q.push_back(from);
    let mut last = from;
    while let Some(a) = q.pop_front() {
        last = a;
        let da = dist[local[a as usize] as usize];
        for &b in g.row(a as usize) {
            if group_of[b as usize] != gid {
                continue;
            }
            let lb = local[b as usize] as usize;
            if dist[lb] == u32::MAX {
                dist[lb] = da + 1;
                parent[lb] = a;
                q.push_back(b);
            }
        }
    }
    last
}

fn centre(g: &Graph, mem: &[u32], local: &[u32], group_of: &[u32], gid: u32) -> u32 {
    if mem.len() <= 2 {
        return mem[0];
    }
    let mut dist = vec![u32::MAX; mem.len()];
    let mut parent = vec![0u32; mem.len()];
    let a = bfs(g, mem, local, group_of, gid, mem[0], &mut dist, &mut parent);
    let b = bfs(g, mem, local, group_of, gid, a, &mut dist, &mut parent);
    let d = dist[local[b as usize] as usize];
    let mut x = b;
    for _ in 0..d / 2 {
        x = parent[local[x as usize] as usize];
    }
    x
}
