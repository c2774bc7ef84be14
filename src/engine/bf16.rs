//! The CPU engine's opt-in bf16 path (`synth --precision bf16`): the convolutions' GEMMs with
//! bf16 operands and f32 accumulation, on the `avx512_bf16` dot product (`vdpbf16ps`, 32
//! multiply-adds per instruction against the f32 FMA's 16).
//!
//! - [`to_bf16`]: f32 → bf16 as `vcvtne2ps2bf16` rounds (nearest even; denormals to signed
//!   zero; NaN kept quiet), so the scalar tail of a row and the vector body agree bit for bit.
//! - [`PackedB`]: a `k × n` f32 matrix (a conv's packed weights) converted once, in the layout
//!   the micro-kernel reads: column panels of [`NR`] columns, inside each the k-pairs in order,
//!   each pair one 32-bit word per column (`B[2p][j]` low, `B[2p+1][j]` high), k padded to even
//!   and n to a multiple of [`NR`] with zeros.
//! - [`convert_rows`], [`convert_in_place`]: a gathered f32 tile (`m × k`) to bf16 rows of `kp`
//!   (k padded to even), the rows padded to a multiple of [`MR`] with zeros; in place, in the
//!   tile's own memory.
//! - [`matmul`]: `C (m×n f32) [+]= A (bf16 rows) · B (packed)`, cut into column blocks that run
//!   as rayon tasks. Each element of C is the same sequence of dot-product instructions whatever
//!   the blocks, tiles or thread count: k is cut into blocks of [`KC`] by `k` alone, and each
//!   block's sum is added to C in k order, so the result is bit-identical whatever the threads.

use super::gemm::Out;
#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Rows of the micro-kernel's register block.
pub const MR: usize = 6;
/// Columns of the micro-kernel's register block (4 vectors of 16 f32): 6 × 4 = 24 accumulators
/// of the 32 vector registers, the rest for B's four vectors and A's broadcast.
pub const NR: usize = 64;
/// k values per block: B's micro-panel (`KC/2` pairs × [`NR`] words, 32 KiB) stays in the 48 KiB
/// L1 while every row block of the tile streams past it.
pub const KC: usize = 256;
/// Rows per block of A: `MC × KC` bf16 (96 KiB) stays in L2 while the panels of a column block
/// are run over it.
const MC: usize = 192;

/// Does this CPU have the instructions ([`matmul`] panics without them)?
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bf16")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// f32 → bf16 bits, as `vcvtne2ps2bf16` converts (Intel SDM, `convert_fp32_to_bfloat16`):
/// zero and denormal inputs give a zero of the same sign, NaN its top half with the quiet bit
/// set, everything else rounds to nearest, ties to even (which carries into the exponent, up to
/// infinity for values past bf16's largest finite).
pub fn to_bf16(x: f32) -> u16 {
    let b = x.to_bits();
    if b & 0x7f80_0000 == 0 {
        return ((b >> 16) & 0x8000) as u16;
    }
    if x.is_nan() {
        return ((b >> 16) | 0x0040) as u16;
    }
    let lsb = (b >> 16) & 1;
    (b.wrapping_add(0x7fff + lsb) >> 16) as u16
}

/// bf16 bits → f32 (exact).
pub fn to_f32(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

/// A `k × n` matrix in the micro-kernel's layout (see the module's header).
#[derive(Clone, Debug)]
pub struct PackedB {
    pub k: usize,
    pub n: usize,
    /// Pairs per panel: `⌈k/2⌉`.
    pub pairs: usize,
    /// `⌈n / NR⌉ × pairs × NR` words.
    pub data: Vec<u32>,
}

impl PackedB {
    /// Pack the row-major `k × n` matrix `b` (each value rounded with [`to_bf16`]).
    pub fn pack(k: usize, n: usize, b: &[f32]) -> PackedB {
        assert!(b.len() >= k * n, "PackedB::pack: shapes");
        let pairs = k.div_ceil(2);
        let panels = n.div_ceil(NR);
        let mut data = vec![0u32; panels * pairs * NR];
        for p in 0..pairs {
            for j in 0..n {
                let lo = to_bf16(b[2 * p * n + j]) as u32;
                let hi = if 2 * p + 1 < k { to_bf16(b[(2 * p + 1) * n + j]) as u32 } else { 0 };
                data[((j / NR) * pairs + p) * NR + j % NR] = lo | (hi << 16);
            }
        }
        PackedB { k, n, pairs, data }
    }

    /// Element (i, j) as the kernel reads it (for tests).
    pub fn get(&self, i: usize, j: usize) -> u16 {
        let w = self.data[((j / NR) * self.pairs + i / 2) * NR + j % NR];
        (if i.is_multiple_of(2) { w } else { w >> 16 }) as u16
    }
}

/// bf16 words per converted row of `k` floats (k padded to even).
pub fn row_words(k: usize) -> usize {
    k.div_ceil(2) * 2
}

/// Rows of a converted tile of `m` rows (padded to a multiple of [`MR`]).
pub fn padded_rows(m: usize) -> usize {
    m.div_ceil(MR) * MR
}

/// Convert the row-major `m × k` f32 tile `a` into `out` (`padded_rows(m) × row_words(k)`
/// bf16), rounding each value with [`to_bf16`] and zeroing the padding.
pub fn convert_rows(m: usize, k: usize, a: &[f32], out: &mut [u16]) {
    assert!(a.len() >= m * k && out.len() >= padded_rows(m) * row_words(k), "convert_rows: shapes");
    // SAFETY: both ranges inside the slices by the assert; they do not overlap (one shared
    // and one exclusive borrow).
    unsafe { convert_raw(m, k, a.as_ptr(), out.as_mut_ptr()) }
}

/// Floats a tile needs to hold `m × k` gathered floats and, converted in place, their
/// [`convert_in_place`] words.
pub fn tile_floats(m: usize, k: usize) -> usize {
    (m * k).max((padded_rows(m) * row_words(k)).div_ceil(2))
}

/// [`convert_rows`] in place: the `m × k` floats at the start of `buf` (at least
/// [`tile_floats`] long) become its first `padded_rows(m) · row_words(k)` bf16 words, which are
/// returned. No second tile is needed: each word lands at or below the bytes of floats already
/// read (word `(r, j)` ends at byte `2(r·kp + j) + 2`, float `(r, j)` starts at `4(r·k + j)`,
/// `kp ≤ k + 1`), and the vector body reads its 32 floats before it writes their 32 words.
pub fn convert_in_place(m: usize, k: usize, buf: &mut [f32]) -> &mut [u16] {
    let words = padded_rows(m) * row_words(k);
    assert!(buf.len() >= tile_floats(m, k), "convert_in_place: shapes");
    let p = buf.as_mut_ptr();
    // SAFETY: inside `buf` by the assert; every write is to bytes already read (above), and
    // both pointers come from the one exclusive borrow.
    unsafe {
        convert_raw(m, k, p, p as *mut u16);
        std::slice::from_raw_parts_mut(p as *mut u16, words)
    }
}

/// # Safety
/// `src` valid for `m·k` floats, `dst` for `padded_rows(m)·row_words(k)` words; where they
/// overlap, `dst` may only start at `src` (see [`convert_in_place`]).
unsafe fn convert_raw(m: usize, k: usize, src: *const f32, dst: *mut u16) {
    let kp = row_words(k);
    let vector = available();
    for r in 0..m {
        let (s, d) = (src.add(r * k), dst.add(r * kp));
        #[cfg(target_arch = "x86_64")]
        let done = if vector { convert_row_avx512(s, d, k) } else { 0 };
        #[cfg(not(target_arch = "x86_64"))]
        let done = { let _ = vector; 0 };
        for j in done..k {
            let v = s.add(j).read();
            d.add(j).write(to_bf16(v));
        }
        for j in k..kp {
            d.add(j).write(0);
        }
    }
    for w in m * kp..padded_rows(m) * kp {
        dst.add(w).write(0);
    }
}

/// The first `32·⌊len/32⌋` of `len` values at `src` into `dst`; returns how many.
///
/// # Safety
/// As [`convert_raw`]'s, for one row.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bf16")]
unsafe fn convert_row_avx512(src: *const f32, dst: *mut u16, len: usize) -> usize {
    let n = len / 32 * 32;
    for i in (0..n).step_by(32) {
        let lo = _mm512_loadu_ps(src.add(i));
        let hi = _mm512_loadu_ps(src.add(i + 16));
        // The second operand fills the low half.
        let v: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
        _mm512_storeu_si512(dst.add(i) as *mut __m512i, v);
    }
    n
}

/// `c (m × b.n, row-major f32) = [c +] a · b`, `a` the bf16 rows of [`convert_rows`] (`m` rows
/// of `row_words(b.k)` words, padded to [`padded_rows`]). The columns are cut into `blocks`
/// column blocks (whole panels) run as rayon tasks; the bits do not depend on the blocks (see
/// the module's header). Panics where the CPU lacks `avx512_bf16` (check [`available`]).
pub fn matmul(m: usize, a: &[u16], b: &PackedB, c: &mut [f32], accumulate: bool, blocks: usize) {
    use rayon::prelude::*;
    let (n, kp) = (b.n, row_words(b.k));
    assert!(available(), "bf16::matmul without avx512_bf16");
    assert!(a.len() >= padded_rows(m) * kp && c.len() >= m * n, "bf16::matmul: shapes");
    if m == 0 || n == 0 {
        return;
    }
    let panels = n.div_ceil(NR);
    let per = panels.div_ceil(blocks.clamp(1, panels));
    let out = Out(c.as_mut_ptr());
    let run = move |bi: usize| {
        let out = out;
        let (p0, p1) = (bi * per, ((bi + 1) * per).min(panels));
        // SAFETY: features checked above; this task writes only the columns of panels p0..p1
        // of `c` (row stride n), disjoint from every other task's, inside `c` by the assert.
        unsafe { block(m, a, kp, b, out.0, n, accumulate, p0, p1) };
    };
    let tasks = panels.div_ceil(per);
    if tasks == 1 {
        run(0);
    } else {
        (0..tasks).into_par_iter().for_each(run);
    }
}

/// Panels `p0..p1` of the product, k blocks outermost (fixed by `b.k` alone), then row blocks
/// of [`MC`], panels, and [`MR`]-row micro-tiles.
///
/// # Safety
/// `avx512f` and `avx512bf16` available; `c` valid for `m` rows of stride `ldc` over the
/// panels' columns, no other thread writing them.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bf16")]
#[allow(clippy::too_many_arguments)]
unsafe fn block(m: usize, a: &[u16], kp: usize, b: &PackedB, c: *mut f32, ldc: usize, accumulate: bool, p0: usize, p1: usize) {
    let pairs = b.pairs;
    let a32 = a.as_ptr() as *const u32;
    let lda = kp / 2;
    let mut edge = [0.0f32; MR * NR];
    for k0 in (0..pairs).step_by(KC / 2) {
        let kc = (KC / 2).min(pairs - k0);
        let load = accumulate || k0 > 0;
        for i0 in (0..m).step_by(MC) {
            let i1 = (i0 + MC).min(m);
            for p in p0..p1 {
                let bp = b.data.as_ptr().add((p * pairs + k0) * NR);
                let (j0, nb) = (p * NR, NR.min(b.n - p * NR));
                for i in (i0..i1).step_by(MR) {
                    let rows = MR.min(m - i);
                    let ap = a32.add(i * lda + k0);
                    let cp = c.add(i * ldc + j0);
                    if rows == MR && nb == NR {
                        kernel(kc, ap, lda, bp, cp, ldc, load);
                    } else {
                        // An edge: through a full-size copy (padding rows of A are zeros,
                        // padding columns of B too; only the real ones are written back).
                        for r in 0..rows {
                            for j in 0..nb {
                                edge[r * NR + j] = if load { *cp.add(r * ldc + j) } else { 0.0 };
                            }
                        }
                        kernel(kc, ap, lda, bp, edge.as_mut_ptr(), NR, true);
                        for r in 0..rows {
                            for j in 0..nb {
                                *cp.add(r * ldc + j) = edge[r * NR + j];
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
unsafe fn block(_: usize, _: &[u16], _: usize, _: &PackedB, _: *mut f32, _: usize, _: bool, _: usize, _: usize) {
    unreachable!("bf16::matmul is refused without avx512_bf16")
}

/// The register block: `C[MR × NR] = [C +] Σ_p A[r][pair p] · B[pair p][j]` over `kc` pairs,
/// A's pair broadcast as one 32-bit word, B's four vectors loaded once per pair.
///
/// # Safety
/// `a` valid for [`MR`] rows of stride `lda` words and `kc` words each, `b` for `kc × NR`
/// words, `c` for [`MR`] rows of stride `ldc` and [`NR`] floats.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bf16")]
#[inline]
unsafe fn kernel(kc: usize, a: *const u32, lda: usize, b: *const u32, c: *mut f32, ldc: usize, load: bool) {
    let mut acc = [[_mm512_setzero_ps(); 4]; MR];
    if load {
        for (r, row) in acc.iter_mut().enumerate() {
            for (v, x) in row.iter_mut().enumerate() {
                *x = _mm512_loadu_ps(c.add(r * ldc + v * 16));
            }
        }
    }
    for p in 0..kc {
        let bp = b.add(p * NR) as *const __m512i;
        type Bh = __m512bh;
        let bv: [Bh; 4] = [
            std::mem::transmute::<__m512i, Bh>(_mm512_loadu_si512(bp)),
            std::mem::transmute::<__m512i, Bh>(_mm512_loadu_si512(bp.add(1))),
            std::mem::transmute::<__m512i, Bh>(_mm512_loadu_si512(bp.add(2))),
            std::mem::transmute::<__m512i, Bh>(_mm512_loadu_si512(bp.add(3))),
        ];
        for (r, row) in acc.iter_mut().enumerate() {
            let av: __m512bh = std::mem::transmute(_mm512_set1_epi32(*a.add(r * lda + p) as i32));
            for (x, &bv) in row.iter_mut().zip(&bv) {
                *x = _mm512_dpbf16_ps(*x, av, bv);
            }
        }
    }
    for (r, row) in acc.iter().enumerate() {
        for (v, &x) in row.iter().enumerate() {
            _mm512_storeu_ps(c.add(r * ldc + v * 16), x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_nearest_even_with_the_instruction_s_special_cases() {
        assert_eq!(to_bf16(1.0), 0x3f80);
        assert_eq!(to_bf16(-2.0), 0xc000);
        // Halfway between 1.0 (0x3f80) and the next bf16 (0x3f81): ties to even, down.
        assert_eq!(to_bf16(f32::from_bits(0x3f80_8000)), 0x3f80);
        // Halfway between 0x3f81 and 0x3f82: ties to even, up.
        assert_eq!(to_bf16(f32::from_bits(0x3f81_8000)), 0x3f82);
        // Above and below halfway.
        assert_eq!(to_bf16(f32::from_bits(0x3f80_8001)), 0x3f81);
        assert_eq!(to_bf16(f32::from_bits(0x3f80_7fff)), 0x3f80);
        // Rounding up across an exponent: the largest mantissa carries into the next power.
        assert_eq!(to_bf16(f32::from_bits(0x3fff_ffff)), 0x4000);
        assert_eq!(to_f32(to_bf16(1.999_999_9)), 2.0);
        // Past bf16's largest finite (0x7f7f): to infinity.
        assert_eq!(to_bf16(f32::MAX), 0x7f80);
        assert_eq!(to_bf16(f32::INFINITY), 0x7f80);
        assert_eq!(to_bf16(f32::NEG_INFINITY), 0xff80);
        // NaN stays NaN, quiet, sign kept (a signalling NaN's payload in the low half would
        // otherwise round into infinity).
        assert_eq!(to_bf16(f32::from_bits(0x7f80_0001)), 0x7fc0);
        assert_eq!(to_bf16(f32::from_bits(0xff81_0000)), 0xffc1);
        assert!(to_f32(to_bf16(f32::NAN)).is_nan());
        // Zeros and denormals: signed zero.
        assert_eq!(to_bf16(0.0), 0);
        assert_eq!(to_bf16(-0.0), 0x8000);
        assert_eq!(to_bf16(f32::from_bits(0x0000_ffff)), 0);
        assert_eq!(to_bf16(-f32::from_bits(0x007f_ffff)), 0x8000);
        // The smallest normal survives.
        assert_eq!(to_bf16(f32::MIN_POSITIVE), 0x0080);
        // Every bf16 value converts to itself.
        for h in 0..=u16::MAX {
            let x = to_f32(h);
            if x.is_finite() && (h & 0x7f80 != 0) {
                assert_eq!(to_bf16(x), h);
            }
        }
    }

    #[test]
    fn the_vector_conversion_matches_the_scalar_one() {
        if !available() {
            eprintln!("skipped: no avx512_bf16");
            return;
        }
        // Values over every exponent, the special cases and ties, rows of odd length (a
        // scalar tail after the vectors).
        let mut v: Vec<f32> = (0..40_000u32).map(|i| f32::from_bits(i.wrapping_mul(0x9e37_79b9))).collect();
        v.extend([0x3f80_8000u32, 0x3f81_8000, 0x3fff_ffff, 0x7f80_0001, 0x0000_ffff, 0x8000_0000].map(f32::from_bits));
        let (m, k) = (v.len() / 101, 101);
        let mut out = vec![1u16; padded_rows(m) * row_words(k)];
        convert_rows(m, k, &v, &mut out);
        let kp = row_words(k);
        for r in 0..m {
            for j in 0..k {
                assert_eq!(out[r * kp + j], to_bf16(v[r * k + j]), "{:#x}", v[r * k + j].to_bits());
            }
            assert_eq!(out[r * kp + k], 0, "k padding");
        }
        assert!(out[m * kp..].iter().all(|&x| x == 0), "row padding");
        // In place, rows of odd and even length: the same words.
        for (m, k) in [(m, k), (3, 1), (7, 64), (1, 33)] {
            let mut buf = vec![0.0f32; tile_floats(m, k)];
            buf[..m * k].copy_from_slice(&v[..m * k]);
            let mut want = vec![0u16; padded_rows(m) * row_words(k)];
            convert_rows(m, k, &v[..m * k], &mut want);
            assert_eq!(convert_in_place(m, k, &mut buf), &want[..], "{m}×{k} in place");
        }
    }

    #[test]
    fn packing_matches_a_scalar_reference() {
        for (k, n) in [(5, 70), (6, 64), (1, 3), (18, 130)] {
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.37).sin() * 3.0).collect();
            let p = PackedB::pack(k, n, &b);
            assert_eq!(p.data.len(), n.div_ceil(NR) * k.div_ceil(2) * NR);
            for i in 0..k.div_ceil(2) * 2 {
                for j in 0..n.div_ceil(NR) * NR {
                    let want = if i < k && j < n { to_bf16(b[i * n + j]) } else { 0 };
                    assert_eq!(p.get(i, j), want, "({i}, {j}) of {k}×{n}");
                }
            }
            // The word layout itself: panel-major, pair-major, the even k in the low half.
            let (i, j) = (k.div_ceil(2) * 2 - 2, n - 1);
            let w = p.data[((j / NR) * p.pairs + i / 2) * NR + j % NR];
            assert_eq!(w & 0xffff, to_bf16(b[i * n + j]) as u32);
        }
    }

    /// The product against an f64 reference of the bf16-rounded operands: every product of two
    /// bf16 values is exact in f32, so the only error is the f32 accumulation, at most about
    /// `k · 2⁻²⁴ · Σ|a·b|` (with the instruction's own intermediate roundings, a few ulps of
    /// the running sum per pair).
    #[test]
    fn the_kernel_matches_an_f64_reference() {
        if !available() {
            eprintln!("skipped: no avx512_bf16");
            return;
        }
        for (m, n, k, acc, blocks) in [(13, 70, 37, false, 1), (6, 64, 2, true, 1), (1, 1, 1, true, 1), (200, 192, 600, true, 3), (7, 130, 513, false, 2)] {
            let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.131).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.291).cos() * 0.5).collect();
            let c0: Vec<f32> = (0..m * n).map(|i| (i as f32 * 0.7).sin()).collect();
            let pb = PackedB::pack(k, n, &b);
            let mut a16 = vec![0u16; padded_rows(m) * row_words(k)];
            convert_rows(m, k, &a, &mut a16);
            let mut c = c0.clone();
            matmul(m, &a16, &pb, &mut c, acc, blocks);
            let kp = row_words(k);
            for i in 0..m {
                for j in 0..n {
                    let (mut r, mut mag) = (if acc { c0[i * n + j] as f64 } else { 0.0 }, 0.0f64);
                    for p in 0..k {
                        let t = to_f32(a16[i * kp + p]) as f64 * to_f32(pb.get(p, j)) as f64;
                        r += t;
                        mag += t.abs();
                    }
                    let tol = (k as f64 + 2.0) * 2f64.powi(-23) * (mag + 1.0);
                    assert!((c[i * n + j] as f64 - r).abs() <= tol, "{m}×{n}×{k} ({i}, {j}): {} vs {r}", c[i * n + j]);
                }
            }
            // The same bits whatever the column blocks and the thread count.
            for (threads, bl) in [(1, 1), (2, 4), (3, 2)] {
                let mut c2 = c0.clone();
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| matmul(m, &a16, &pb, &mut c2, acc, bl));
                assert_eq!(c2, c, "{threads} threads, {bl} blocks");
            }
        }
    }
}
