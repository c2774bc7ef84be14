//! Safe row-major f32 matrix products over the `gemm` crate.
//!
//! Every call is single-threaded (`Parallelism::None`): the engines parallelize over tiles of
//! rows whose boundaries depend only on the shapes, never on the thread count, and the `gemm`
//! kernel's own reduction order is fixed for a given shape, so results are bit-identical
//! whatever the number of threads.

use gemm::Parallelism;

/// `c (m×n) = [c +] a (m×k) · b (k×n)`, all row-major and contiguous.
pub fn matmul(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32], accumulate: bool) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n, "matmul: shapes");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    // SAFETY: the asserts above keep every access of the m×k, k×n and m×n row-major views
    // inside the slices; `c` is exclusively borrowed.
    unsafe {
        gemm::gemm(
            m, n, k,
            c.as_mut_ptr(), 1, n as isize, accumulate,
            a.as_ptr(), 1, k as isize,
            b.as_ptr(), 1, n as isize,
            1.0f32, 1.0f32, false, false, false,
            Parallelism::None,
        );
    }
}

/// Tasks a product is cut into at least (row tiles × column blocks), where the output has
/// enough columns: a deep level has only one to a few row tiles, and with fewer tasks than a
/// few per worker the last one runs alone (at 256², a fifth of a step's wall time on 2
/// threads went to workers waiting for the last tile of a deep level).
const MIN_TASKS: usize = 8;
/// Narrowest column block worth a GEMM call of its own.
const MIN_BLOCK_COLS: usize = 64;

/// Column blocks per row tile for an output of `cols` columns cut into `row_tiles` row tiles:
/// the smallest power of two reaching [`MIN_TASKS`] tasks in all, blocks at least
/// [`MIN_BLOCK_COLS`] wide. Depends only on the shapes, never on the thread count.
pub fn col_blocks(row_tiles: usize, cols: usize) -> usize {
    let mut b = 1;
    while row_tiles * b < MIN_TASKS && cols / (2 * b) >= MIN_BLOCK_COLS {
        b *= 2;
    }
    b
}

/// The output's base pointer, shared by tasks that write disjoint column ranges of it.
#[derive(Clone, Copy)]
pub(super) struct Out(pub(super) *mut f32);
// SAFETY: only used by the column-block products below and `bf16::matmul`'s, where every task
// writes its own columns of an exclusively borrowed output.
unsafe impl Send for Out {}
unsafe impl Sync for Out {}

/// Width of each of `blocks` column blocks of `n` columns (a multiple of 16 unless it is `n`).
fn block_width(n: usize, blocks: usize) -> usize {
    n.div_ceil(blocks.max(1)).next_multiple_of(16).min(n.max(1))
}

/// [`matmul`] with the `n` columns cut into `blocks` column blocks that run as parallel rayon
/// tasks (block `b` covers columns `b·w..` for `w = ⌈n / blocks⌉` rounded up to 16), so that a
/// product with few rows still keeps every worker busy. The blocks depend only on `n` and
/// `blocks`, each is one single-threaded `gemm` call, so the result is the same bits whatever
/// the thread count. `blocks == 1` is exactly [`matmul`].
pub fn matmul_col_blocks(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
    accumulate: bool,
    blocks: usize,
) {
    use rayon::prelude::*;
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n, "matmul_col_blocks: shapes");
    let w = block_width(n, blocks);
    if w >= n || m == 0 || k == 0 {
        return matmul(m, n, k, a, b, c, accumulate);
    }
    let out = Out(c.as_mut_ptr());
    (0..n.div_ceil(w)).into_par_iter().for_each(move |bi| {
        let out = out;
        let j0 = bi * w;
        let nb = w.min(n - j0);
        // SAFETY: columns j0..j0+nb of the m×n row-major `c` (row stride n) and of the k×n
        // row-major `b` lie inside the slices by the assert; blocks are disjoint, so no two
        // tasks write the same element, and `c` is exclusively borrowed for the whole call.
        unsafe {
            gemm::gemm(
                m, nb, k,
                out.0.add(j0), 1, n as isize, accumulate,
                a.as_ptr(), 1, k as isize,
                b.as_ptr().add(j0), 1, n as isize,
                1.0f32, 1.0f32, false, false, false,
                Parallelism::None,
            );
        }
    });
}

/// `c (m×m) = aᵀ a` for `a` row-major `k×m` (a Gram matrix without the normalization).
pub fn gram(m: usize, k: usize, a: &[f32], c: &mut [f32]) {
    assert!(a.len() >= k * m && c.len() >= m * m, "gram: shapes");
    if k == 0 {
        c[..m * m].fill(0.0);
        return;
    }
    // SAFETY: lhs is aᵀ (m×k): element (i, p) at a[p*m + i]; rhs is a (k×m): element (p, j) at
    // a[p*m + j]; both inside `a` by the assert, `c` exclusively borrowed.
    unsafe {
        gemm::gemm(
            m, m, k,
            c.as_mut_ptr(), 1, m as isize, false,
            a.as_ptr(), m as isize, 1,
            a.as_ptr(), 1, m as isize,
            1.0f32, 1.0f32, false, false, false,
            Parallelism::None,
        );
    }
}

/// [`gram`] computed as its upper triangle in column blocks, then mirrored: block `b` (columns
/// `j0..j1`, as in [`matmul_col_blocks`]) computes only rows `0..j1`, and the blocks run as
/// parallel rayon tasks. At least `blocks` blocks, and one per 64 columns, so a 512-channel
/// Gram costs 56% of the full product. The result is exactly symmetric and the same bits
/// whatever the thread count (the blocks depend only on `m` and `blocks`).
pub fn gram_sym(m: usize, k: usize, a: &[f32], c: &mut [f32], blocks: usize) {
    use rayon::prelude::*;
    assert!(a.len() >= k * m && c.len() >= m * m, "gram_sym: shapes");
    let w = block_width(m, blocks.max(m / MIN_BLOCK_COLS));
    if w >= m || k == 0 {
        return gram(m, k, a, c);
    }
    let out = Out(c.as_mut_ptr());
    (0..m.div_ceil(w)).into_par_iter().for_each(move |bi| {
        let out = out;
        let j0 = bi * w;
        let nb = w.min(m - j0);
        let rows = j0 + nb;
        // SAFETY: as in `gram`, restricted to rows 0..rows and columns j0..j0+nb of `c` (row
        // stride m) and to columns j0..j0+nb of the rhs `a` (k×m, row stride m), all inside
        // the slices by the assert; blocks own disjoint columns and `c` is exclusively
        // borrowed for the whole call.
        unsafe {
            gemm::gemm(
                rows, nb, k,
                out.0.add(j0), 1, m as isize, false,
                a.as_ptr(), m as isize, 1,
                a.as_ptr().add(j0), 1, m as isize,
                1.0f32, 1.0f32, false, false, false,
                Parallelism::None,
            );
        }
    });
    for i in 1..m {
        for j in 0..i {
            c[i * m + j] = c[j * m + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_and_gram_match_naive() {
        let (m, n, k) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.71).cos()).collect();
        let mut c = vec![1.0f32; m * n];
        matmul(m, n, k, &a, &b, &mut c, true);
        for i in 0..m {
            for j in 0..n {
                let r: f32 = 1.0 + (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum::<f32>();
                assert!((c[i * n + j] - r).abs() < 1e-5);
            }
        }
        // Column blocks: the same product, and the same bits whatever the thread count.
        let (m2, n2, k2) = (37, 150, 29);
        let a2: Vec<f32> = (0..m2 * k2).map(|i| (i as f32 * 0.13).sin()).collect();
        let b2: Vec<f32> = (0..k2 * n2).map(|i| (i as f32 * 0.29).cos()).collect();
        let blocked = |threads: usize| {
            let mut c2 = vec![0.5f32; m2 * n2];
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| matmul_col_blocks(m2, n2, k2, &a2, &b2, &mut c2, true, 4));
            c2
        };
        let c2 = blocked(1);
        assert_eq!(c2, blocked(3));
        for i in 0..m2 {
            for j in 0..n2 {
                let r: f32 = 0.5 + (0..k2).map(|p| a2[i * k2 + p] * b2[p * n2 + j]).sum::<f32>();
                assert!((c2[i * n2 + j] - r).abs() < 1e-4, "({i}, {j}): {} vs {r}", c2[i * n2 + j]);
            }
        }
        let mut g3 = vec![0.0f32; n2 * n2];
        gram_sym(n2, k2, &b2, &mut g3, 4);
        for i in 0..n2 {
            for j in 0..n2 {
                let r: f32 = (0..k2).map(|p| b2[p * n2 + i] * b2[p * n2 + j]).sum();
                assert!((g3[i * n2 + j] - r).abs() < 1e-4);
                assert_eq!(g3[i * n2 + j], g3[j * n2 + i]);
            }
        }
        let mut g = vec![0.0f32; k * k];
        // a as an m×k matrix: Gram over its m rows.
        gram(k, m, &a, &mut g);
        for i in 0..k {
            for j in 0..k {
                let r: f32 = (0..m).map(|p| a[p * k + i] * a[p * k + j]).sum();
                assert!((g[i * k + j] - r).abs() < 1e-5);
            }
        }
    }
}
