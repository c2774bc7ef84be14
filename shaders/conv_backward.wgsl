// Surface convolution, backward to the input: dx = gatherᵀ(dz) · Wᵀ-per-tap as an implicit
// GEMM (prefix of gemm_core.wgsl). Row r of A holds, per tap t, the weighted sum of dz over
// the (target, tap t) slots whose forward neighbourhood reads location r: the transposed
// tables regrouped by (source, tap) (`bt_offsets` over `bt_slots`, ascending slots within a
// group, the CPU engine's summation order). A gather: every output is written by one thread.

struct Params {
    m: u32, n: u32, k: u32, cg: u32,
    corners: u32, weighted: u32, pad0: u32, pad1: u32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> dz: array<f32>;
@group(0) @binding(2) var<storage, read> bt_offsets: array<u32>;
@group(0) @binding(3) var<storage, read> bt_slots: array<u32>;
@group(0) @binding(4) var<storage, read> tap_weight: array<f32>;
@group(0) @binding(5) var<storage, read> w: array<f32>;
@group(0) @binding(6) var<storage, read_write> dx: array<f32>;

const A_K_FASTEST: bool = true;

fn k_extent() -> u32 {
    return p.k;
}

fn init_c(r: u32, c: u32) -> f32 {
    return 0.0;
}

fn load_a(r: u32, k: u32) -> f32 {
    let tap = k / p.cg;
    let ch = k % p.cg;
    let o = r * 9u + tap;
    let per_target = 9u * p.corners;
    var s = 0.0;
    for (var q = ld_bt_offsets(o); q < ld_bt_offsets(o + 1u); q++) {
        let slot = ld_bt_slots(q);
        let v = ld_dz((slot / per_target) * p.cg + ch);
        if (p.weighted == 0u) {
            s += v;
        } else {
            s += ld_tap_weight(slot) * v;
        }
    }
    return s;
}

// B = the forward-packed weights read transposed per tap: row k = tap · cout + o, column
// c = input channel i is w_forward[(tap · cin + i) · cout + o] (the same floats as the CPU
// engine's backward packing, so one copy of the weights serves both directions).
fn load_b(k: u32, c: u32) -> f32 {
    return ld_w(((k / p.cg) * p.n + c) * p.cg + k % p.cg);
}

fn store_c(r: u32, c: u32, v: f32) {
    st_dx(r * p.n + c, v);
}
