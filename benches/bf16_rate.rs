//! Whether the CPU engine's bf16 path (`synth --precision bf16`, docs/synth.md) can pay: the multiply-add rate of the
//! `avx512_bf16` dot product (`_mm512_dpbf16_ps`, 32 bf16 products per instruction) against the
//! f32 FMA (`_mm512_fmadd_ps`, 16) on this CPU, 12 independent accumulators each so that the
//! rate is the issue rate, not the latency. Prints one JSON line: G multiply-adds per CPU second
//! (CPU time of this thread, so a shared machine's load changes the figure little), the best of
//! three tries each. `cargo bench --bench bf16_rate`; prints `{"avx512_bf16": false}` where the
//! CPU lacks the instructions.

fn thread_cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

#[cfg(target_arch = "x86_64")]
mod rate {
    use std::arch::x86_64::*;

    /// `n` rounds of 12 dot-product instructions; returns a value so nothing is optimized away.
    #[target_feature(enable = "avx512f,avx512bf16")]
    pub unsafe fn bf16(n: usize) -> f32 {
        let x = _mm512_cvtne2ps_pbh(_mm512_set1_ps(1.0001), _mm512_set1_ps(0.9999));
        let y = _mm512_cvtne2ps_pbh(_mm512_set1_ps(1e-8), _mm512_set1_ps(1e-8));
        let mut a = [_mm512_setzero_ps(); 12];
        for _ in 0..n {
            for acc in a.iter_mut() {
                *acc = _mm512_dpbf16_ps(*acc, x, y);
            }
        }
        a.iter().map(|&v| _mm512_reduce_add_ps(v)).sum()
    }

    /// `n` rounds of 12 FMA instructions.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn f32(n: usize) -> f32 {
        let (x, y) = (_mm512_set1_ps(1.0001), _mm512_set1_ps(1e-8));
        let mut a = [_mm512_setzero_ps(); 12];
        for _ in 0..n {
            for acc in a.iter_mut() {
                *acc = _mm512_fmadd_ps(x, y, *acc);
            }
        }
        a.iter().map(|&v| _mm512_reduce_add_ps(v)).sum()
    }
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bf16") {
        let n = 50_000_000;
        let best = |f: &dyn Fn() -> f32, macs: f64| {
            (0..3)
                .map(|_| {
                    let c0 = thread_cpu_seconds();
                    std::hint::black_box(f());
                    macs / (thread_cpu_seconds() - c0).max(0.01) / 1e9
                })
                .fold(0.0f64, f64::max)
        };
        // SAFETY: both target features were detected above.
        let bf = best(&|| unsafe { rate::bf16(n) }, 12.0 * 32.0 * n as f64);
        let fm = best(&|| unsafe { rate::f32(n) }, 12.0 * 16.0 * n as f64);
        println!("{}", serde_json::json!({"avx512_bf16": true, "bf16_gmac_per_cpu_s": bf, "f32_fma_gmac_per_cpu_s": fm, "ratio": bf / fm}));
        return;
    }
    println!("{}", serde_json::json!({"avx512_bf16": false}));
}
