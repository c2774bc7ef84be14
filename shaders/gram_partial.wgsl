// Split-K Gram: partial[chunk] = F[rows of chunk]ᵀ · F[rows of chunk] (prefix of
// gemm_core.wgsl; m = n = channels, k = rows per chunk, workgroup z = chunk). The partials
// are summed in chunk order by gram_loss.wgsl: no float atomics, the same bits every run.

struct Params {
    m: u32, n: u32, k: u32, rows: u32,
}
@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> f: array<f32>;
@group(0) @binding(2) var<storage, read_write> partial: array<f32>;

const A_K_FASTEST: bool = false;

// The last chunk is shorter: its k range ends at the last row.
fn k_extent() -> u32 {
    return min(p.k, p.rows - chunk * p.k);
}

fn init_c(r: u32, c: u32) -> f32 {
    return 0.0;
}

fn load_a(i: u32, k: u32) -> f32 {
    return ld_f((chunk * p.k + k) * p.m + i);
}

fn load_b(k: u32, j: u32) -> f32 {
    return ld_f((chunk * p.k + k) * p.n + j);
}

fn store_c(i: u32, j: u32, v: f32) {
    st_partial(chunk * p.m * p.n + i * p.n + j, v);
}
