// One chosen layer's Gram, loss term and loss gradient in one workgroup: each thread owns the
// entries e ≡ thread (mod 256): G[e] = (Σ_chunks partial[chunk][e], in chunk order) · inv_n,
// D[e] = coef · (G[e] − T[e]), and its share of Σ (G − T)²; the shares are reduced as a fixed
// binary tree, so the loss has the same bits on every run.

struct Params {
    c2: u32, chunks: u32, slot: u32, pad0: u32,
    inv_n: f32, coef: f32, scale: f32, pad1: f32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> partial: array<f32>;
@group(0) @binding(2) var<storage, read> target_gram: array<f32>;
@group(0) @binding(3) var<storage, read_write> gram: array<f32>;
@group(0) @binding(4) var<storage, read_write> diff: array<f32>;
@group(0) @binding(5) var<storage, read_write> loss: array<f32>;

var<workgroup> shares: array<f32, 256>;

@compute @workgroup_size(256, 1, 1)
fn main(@builtin(local_invocation_index) li: u32) {
    var acc = 0.0;
    for (var e = li; e < p.c2; e += 256u) {
        var s = 0.0;
        for (var ch = 0u; ch < p.chunks; ch++) {
            s += ld_partial(ch * p.c2 + e);
        }
        let g = s * p.inv_n;
        st_gram(e, g);
        let d = g - ld_target_gram(e);
        st_diff(e, d * p.coef);
        acc += d * d;
    }
    shares[li] = acc;
    workgroupBarrier();
    for (var half = 128u; half > 0u; half >>= 1u) {
        if (li < half) {
            shares[li] += shares[li + half];
        }
        workgroupBarrier();
    }
    if (li == 0u) {
        st_loss(p.slot, shares[0] * p.scale);
    }
}
