// gram_loss.wgsl with the first levels of its loss tree done by subgroup shuffles instead of
// workgroup memory and barriers (chosen where the adapter has Features::SUBGROUP; see
// docs/gpu.md). The same bits as gram_loss.wgsl, by construction:
//
// - the tree is the same. gram_loss.wgsl's thread s owns share s (entries e ≡ s mod 256) and
//   level `half` (128, 64, …, 1) adds share s + half into share s. Here threads are numbered by
//   their subgroup, not by local_invocation_index (whose mapping to subgroups is the driver's):
//   lane t of block b (W consecutive lanes of a subgroup, W = the adapter's smallest subgroup
//   size, a power of two) owns share s = t · (256 / W) + b. Level half = (W / 2) · (256 / W)
//   then pairs lane t with lane t ^ (W / 2), …, level 256 / W with lane t ^ 1: W's levels are
//   butterflies of subgroupShuffleXor within the block, after which every lane of the block
//   holds share b's value (a + b and b + a are the same float); the remaining levels
//   (half = 128 / W … 1) run over shares[0 .. 256 / W] in workgroup memory as before.
// - the numbering does not depend on the actual subgroup size (any multiple of W), so it holds
//   on adapters whose subgroup size varies between pipelines.
// No `enable subgroups;`: naga 30 rejects the directive ("not yet implemented") and takes the
// subgroup builtins when the device has Features::SUBGROUP (its validator's capability).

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
// Replaced by the engine with the adapter's smallest subgroup size (kernels.rs).
const W: u32 = 8u;

@compute @workgroup_size(256, 1, 1)
fn main(
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
    @builtin(subgroup_id) sg: u32,
) {
    let t = lane % W;
    let b = sg * (size / W) + lane / W;
    let s = t * (256u / W) + b;
    var acc = 0.0;
    for (var e = s; e < p.c2; e += 256u) {
        var sum = 0.0;
        for (var ch = 0u; ch < p.chunks; ch++) {
            sum += ld_partial(ch * p.c2 + e);
        }
        let g = sum * p.inv_n;
        st_gram(e, g);
        let d = g - ld_target_gram(e);
        st_diff(e, d * p.coef);
        acc += d * d;
    }
    for (var o = W / 2u; o > 0u; o >>= 1u) {
        acc += subgroupShuffleXor(acc, o);
    }
    if (t == 0u) {
        shares[b] = acc;
    }
    workgroupBarrier();
    for (var half = 128u / W; half > 0u; half >>= 1u) {
        if (s < half) {
            shares[s] += shares[s + half];
        }
        workgroupBarrier();
    }
    if (s == 0u) {
        st_loss(p.slot, shares[0] * p.scale);
    }
}
