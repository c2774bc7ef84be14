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
