//! Disjoint sets (union–find with path halving) over `0..n`, for the connected-component
//! labellings the stages need (mesh bodies, UV charts). Labels are numbered by lowest member,
//! so they are deterministic.

pub struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    pub fn new(n: usize) -> Self {
        DisjointSets { parent: (0..n as u32).collect() }
    }

    pub fn find(&mut self, mut x: u32) -> u32 {
        let p = &mut self.parent;
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }

    /// Join the sets of `a` and `b` (the lower root becomes the root).
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }

    /// A label per element, 0.. in order of each set's lowest element, and the set count.
    pub fn labels(mut self) -> (Vec<u32>, usize) {
        let n = self.parent.len();
        let mut label = vec![u32::MAX; n];
        let mut out = vec![0u32; n];
        let mut count = 0u32;
        for x in 0..n {
            let r = self.find(x as u32) as usize;
            if label[r] == u32::MAX {
                label[r] = count;
                count += 1;
            }
            out[x] = label[r];
        }
        (out, count as usize)
    }
}
