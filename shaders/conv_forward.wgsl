// Surface convolution, forward: y = ReLU(bias + gather(x) · W) as an implicit GEMM (prefix of
// gemm_core.wgsl). Row r of A is the 3×3 neighbourhood of location r, tap-major
// (k = tap · cin + channel): bilinear (`corners` weighted corners) at level 0, nearest deeper,
// summed in corner order exactly as the CPU engine does.

struct Params {
    m: u32, n: u32, k: u32, cin: u32,
    corners: u32, weighted: u32, pad0: u32, pad1: u32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> x: array<f32>;
@group(0) @binding(2) var<storage, read> tap_index: array<u32>;
@group(0) @binding(3) var<storage, read> tap_weight: array<f32>;
@group(0) @binding(4) var<storage, read> w: array<f32>;
@group(0) @binding(5) var<storage, read> bias: array<f32>;
@group(0) @binding(6) var<storage, read_write> y: array<f32>;

const A_K_FASTEST: bool = true;

fn k_extent() -> u32 {
    return p.k;
}

fn init_c(r: u32, c: u32) -> f32 {
    return ld_bias(c);
}

fn load_a(r: u32, k: u32) -> f32 {
    let tap = k / p.cin;
    let ch = k % p.cin;
    let base = (r * 9u + tap) * p.corners;
    if (p.weighted == 0u) {
        var s = ld_x(ld_tap_index(base) * p.cin + ch);
        for (var j = 1u; j < p.corners; j++) {
            s += ld_x(ld_tap_index(base + j) * p.cin + ch);
        }
        return s;
    }
    var s = ld_tap_weight(base) * ld_x(ld_tap_index(base) * p.cin + ch);
    for (var j = 1u; j < p.corners; j++) {
        s += ld_tap_weight(base + j) * ld_x(ld_tap_index(base + j) * p.cin + ch);
    }
    return s;
}

fn load_b(k: u32, c: u32) -> f32 {
    return ld_w(k * p.n + c);
}

fn store_c(r: u32, c: u32, v: f32) {
    st_y(r * p.n + c, max(v, 0.0));
}
