// The GEMM core for products with at most 4 output columns (appended after an op's prefix,
// like gemm_core.wgsl, whose contract it shares): the first convolution's backward, whose
// output has the 3 colour channels. gemm_core's 64 × 64 tile would compute 61 wasted columns
// of every row; here a workgroup computes a 128 × 4 tile, each of the 256 threads one row and
// two columns, so the gathered A tile (the expensive part) is loaded once per 128 rows and the
// arithmetic is that of 4 columns.
//
// Every output is still one thread's fma chain over k in ascending order, starting from
// init_c: the same bits as gemm_core would give (tiling never changes an output's sum).

const BM: u32 = 128u;
const BN: u32 = 4u;
const BK: u32 = 8u;

var<workgroup> tile_a: array<f32, 1024>; // BK × BM, k-major
var<workgroup> tile_b: array<f32, 32>; // BK × BN, k-major
var<private> chunk: u32;

@compute @workgroup_size(256, 1, 1)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    chunk = wid.z;
    let tiles_n = (p.n + BN - 1u) / BN;
    let tile = wid.y * nwg.x + wid.x;
    let tm = tile / tiles_n;
    let tn = tile % tiles_n;
    if (tm * BM >= p.m) {
        return;
    }
    let row0 = tm * BM;
    let col0 = tn * BN;
    let lr = li / 2u;
    let lc = (li % 2u) * 2u;
    let r = row0 + lr;
    var acc: array<f32, 2>;
    for (var j = 0u; j < 2u; j++) {
        let c = col0 + lc + j;
        var v = 0.0;
        if (r < p.m && c < p.n) {
            v = init_c(r, c);
        }
        acc[j] = v;
    }
    let kend = k_extent();
    for (var k0 = 0u; k0 < kend; k0 += BK) {
        for (var e = 0u; e < 4u; e++) {
            let idx = li + 256u * e;
            var ka: u32;
            var ra: u32;
            if (A_K_FASTEST) {
                ka = idx % BK;
                ra = idx / BK;
            } else {
                ra = idx % BM;
                ka = idx / BM;
            }
            let gr = row0 + ra;
            let gk = k0 + ka;
            var va = 0.0;
            if (gr < p.m && gk < kend) {
                va = load_a(gr, gk);
            }
            tile_a[ka * BM + ra] = va;
        }
        if (li < BK * BN) {
            let cb = li % BN;
            let kb = li / BN;
            let gc = col0 + cb;
            let gkb = k0 + kb;
            var vb = 0.0;
            if (gc < p.n && gkb < kend) {
                vb = load_b(gkb, gc);
            }
            tile_b[kb * BN + cb] = vb;
        }
        workgroupBarrier();
        for (var kk = 0u; kk < BK; kk++) {
            let a = tile_a[kk * BM + lr];
            for (var j = 0u; j < 2u; j++) {
                acc[j] = fma(a, tile_b[kk * BN + lc + j], acc[j]);
            }
        }
        workgroupBarrier();
    }
    for (var j = 0u; j < 2u; j++) {
        let c = col0 + lc + j;
        if (r < p.m && c < p.n) {
            store_c(r, c, acc[j]);
        }
    }
}
