// The gradient of a layer's loss terms w.r.t. its features, added to the stage's gradient:
// g (rows × c) = [g +] F (rows × c) · D (c × c), with D = coef · (G − T) from gram_loss.wgsl
// (prefix of gemm_core.wgsl). Another feature-space term of the same layer (a content loss)
// is one more product or pointwise pass on `g` after this one.

struct Params {
    m: u32, n: u32, k: u32, accumulate: u32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> f: array<f32>;
@group(0) @binding(2) var<storage, read> d: array<f32>;
@group(0) @binding(3) var<storage, read_write> g: array<f32>;

const A_K_FASTEST: bool = true;

fn k_extent() -> u32 {
    return p.k;
}

fn init_c(r: u32, c: u32) -> f32 {
    if (p.accumulate != 0u) {
        return ld_g(r * p.n + c);
    }
    return 0.0;
}

fn load_a(r: u32, k: u32) -> f32 {
    return ld_f(r * p.k + k);
}

fn load_b(k: u32, c: u32) -> f32 {
    return ld_d(k * p.n + c);
}

fn store_c(r: u32, c: u32, v: f32) {
    st_g(r * p.n + c, v);
}
