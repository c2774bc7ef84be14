// The tiled, register-blocked f32 GEMM shared by every matrix product of the GPU engine
// (appended after an op's prefix by src/engine/gpu/kernels.rs).
//
// C (m × n) = init_c + A (m × k) · B (k × n). The prefix defines the uniform `p` (with fields
// m, n, k), `k_extent()` (the k range of this workgroup's chunk), `A_K_FASTEST` (how threads
// walk the A tile: along k when a row's k values are contiguous, along rows otherwise), and the
// functions init_c, load_a, load_b, store_c.
// A and B are never materialized: load_a is where the surface gather happens, so the A tile in
// workgroup memory is the only im2col there is.
//
// One workgroup computes a BM × BN tile with 16 × 16 threads, each a 4 × 4 block of outputs
// (rows ly + 16 i, columns lx + 16 j, so that stores are coalesced along columns). The k loop
// runs in ascending order and the reduction of each output is done by one thread: the result is
// the same on every run of the same adapter. Tiles are numbered across a 2D grid of workgroups
// (x + y · num_workgroups.x) so that any number of tiles fits the 65535-per-dimension limit;
// workgroup z is the split-K chunk for the ops that use one (`chunk`).

const BM: u32 = 64u;
const BN: u32 = 64u;
const BK: u32 = 16u;

var<workgroup> tile_a: array<f32, 1024>; // BK × BM, k-major
var<workgroup> tile_b: array<f32, 1024>; // BK × BN, k-major
var<private> chunk: u32;

@compute @workgroup_size(16, 16, 1)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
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
    var acc: array<f32, 16>;
    for (var i = 0u; i < 4u; i++) {
        for (var j = 0u; j < 4u; j++) {
            let r = row0 + lid.y + 16u * i;
            let c = col0 + lid.x + 16u * j;
            var v = 0.0;
            if (r < p.m && c < p.n) {
                v = init_c(r, c);
            }
            acc[i * 4u + j] = v;
        }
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
            let cb = idx % BN;
            let kb = idx / BN;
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
            var a: array<f32, 4>;
            var b: array<f32, 4>;
            for (var i = 0u; i < 4u; i++) {
                a[i] = tile_a[kk * BM + lid.y + 16u * i];
                b[i] = tile_b[kk * BN + lid.x + 16u * i];
            }
            for (var i = 0u; i < 4u; i++) {
                for (var j = 0u; j < 4u; j++) {
                    acc[i * 4u + j] = fma(a[i], b[j], acc[i * 4u + j]);
                }
            }
        }
        workgroupBarrier();
    }
    for (var i = 0u; i < 4u; i++) {
        for (var j = 0u; j < 4u; j++) {
            let r = row0 + lid.y + 16u * i;
            let c = col0 + lid.x + 16u * j;
            if (r < p.m && c < p.n) {
                store_c(r, c, acc[i * 4u + j]);
            }
        }
    }
}
