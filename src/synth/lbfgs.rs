//! L-BFGS in the box [0, 1], over the flat texel vector: the optimizer only sees
//! texels → (loss, gradient), so the border ties (`ties::Tied`) and the GPU engine's host loop
//! work with it as they do with Adam.
//!
//! One *iteration* from the iterate x (loss f, gradient g known):
//! 1. the active set: texels at a bound whose gradient pushes them out (x = 0, g > 0 or x = 1,
//!    g < 0) are held there; g̃ is g with them zeroed;
//! 2. the direction d = −H·g̃ by the two-loop recursion over the last `memory` pairs (s, y),
//!    H₀ = γ·I with γ = sᵀy / yᵀy of the newest pair; with no pair yet (a scale's start, after a
//!    reset) steepest descent scaled so that its largest component is `lr` (`--lr`, as Adam's
//!    first step moves a texel by about lr), then zeroed on the active set again;
//! 3. a projected backtracking line search: trial x(α) = clamp(x + α·d, 0, 1) from α = 1,
//!    accepted under Armijo's condition f(x(α)) ≤ f + c₁·gᵀ(x(α) − x), c₁ = 1e-4; after a
//!    rejection α shrinks by the minimizer of the quadratic through f, the slope and the trial
//!    (clipped to [0.1, 0.5]·α). At most [`MAX_TRIALS`] evaluations per iteration: when all
//!    fail, the history is dropped and the next iteration is a steepest-descent one, whose own
//!    line search keeps backtracking until a trial is accepted (so the loss never rises: the
//!    iterate only moves to accepted points);
//! 4. the pair s = x(α) − x, y = g(x(α)) − g is kept when sᵀy > 1e-10·yᵀy (positive curvature;
//!    the projection can make it fail), the oldest dropped past `memory`.
//!
//! **Every loss and gradient evaluation is one step** of `--steps` (one row of `loss.csv`, one
//! tick of the progress bar, the same cost as an Adam step): a row holds the loss of the point
//! evaluated at that step, a rejected trial's included; the texture (and its final loss) is the
//! last accepted iterate, never a rejected trial. The first step of a scale evaluates its start.
//!
//! Deterministic: the dot products are f64 sums in index order, one thread whatever
//! `--threads` (at 2048², 8.1M floats, the 4·memory passes of an iteration take well under a
//! second against a step's minute), the updates elementwise f32.
//!
//! Resume: the state between two evaluations is the iterate (the checkpoint's texels), its loss
//! and gradient, the history, and inside a line search its trial count and next α; the
//! direction is recomputed from them (the same bits), so a checkpoint may be written after any
//! step and `--resume` gives the bytes of an uninterrupted run.

/// Evaluations one line search may spend before the history is dropped.
pub const MAX_TRIALS: u32 = 10;
/// Armijo's sufficient-decrease constant.
pub const C1: f64 = 1e-4;
/// The default number of (s, y) pairs kept (`--lbfgs-history`).
pub const DEFAULT_MEMORY: usize = 10;

/// L-BFGS's state; everything a checkpoint stores.
#[derive(Clone, Debug, PartialEq)]
pub struct Lbfgs {
    /// Pairs kept at most.
    pub memory: usize,
    /// Floats per vector (3 × texels).
    pub n: usize,
    /// s = x_{k+1} − x_k, oldest first, one vector after the other (contiguous, so that a
    /// checkpoint writes them without a copy).
    pub s: Vec<f32>,
    /// y = g_{k+1} − g_k, as `s`.
    pub y: Vec<f32>,
    /// Gradient at the iterate; empty before the iterate was evaluated.
    pub g: Vec<f32>,
    /// Loss at the iterate (meaningful when `g` is not empty).
    pub f: f64,
    /// Trials of the current line search done and rejected (0: the next evaluation is the
    /// iteration's first trial).
    pub trials: u32,
    /// Step of the next trial (1 at an iteration's first).
    pub alpha: f64,
}

/// Σ aᵢ·bᵢ in f64, in index order.
pub fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).fold(0.0f64, |acc, (&x, &y)| acc + x as f64 * y as f64)
}

/// What one evaluation did to the iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The iterate was evaluated (a scale's first step).
    Started,
    /// The trial was accepted: it is the new iterate.
    Accepted,
    /// The trial was rejected; the line search goes on (or, past [`MAX_TRIALS`], restarts).
    Rejected,
}

impl Lbfgs {
    pub fn new(memory: usize, n: usize) -> Lbfgs {
        Lbfgs { memory: memory.max(1), n, s: Vec::new(), y: Vec::new(), g: Vec::new(), f: 0.0, trials: 0, alpha: 1.0 }
    }

    /// Pairs held.
    pub fn pairs(&self) -> usize {
        if self.n == 0 { 0 } else { self.s.len() / self.n }
    }

    fn sj(&self, j: usize) -> &[f32] {
        &self.s[j * self.n..(j + 1) * self.n]
    }

    fn yj(&self, j: usize) -> &[f32] {
        &self.y[j * self.n..(j + 1) * self.n]
    }

    /// Whether the iterate still needs its first evaluation.
    pub fn needs_start(&self) -> bool {
        self.g.is_empty()
    }

    /// The search direction at iterate `x` (see the module comment), `lr` scaling a
    /// steepest-descent step.
    pub fn direction(&self, x: &[f32], lr: f64) -> Vec<f32> {
        let free = |i: usize| !((x[i] <= 0.0 && self.g[i] > 0.0) || (x[i] >= 1.0 && self.g[i] < 0.0));
        let mut q: Vec<f32> = (0..x.len()).map(|i| if free(i) { self.g[i] } else { 0.0 }).collect();
        let k = self.pairs();
        if k == 0 {
            let gmax = q.iter().fold(0.0f32, |m, &v| m.max(v.abs())) as f64;
            let scale = if gmax > 0.0 { (lr / gmax) as f32 } else { 0.0 };
            q.iter_mut().for_each(|v| *v *= -scale);
            return q;
        }
        let rho: Vec<f64> = (0..k).map(|j| 1.0 / dot(self.sj(j), self.yj(j))).collect();
        let mut a = vec![0.0f64; k];
        for j in (0..k).rev() {
            a[j] = rho[j] * dot(self.sj(j), &q);
            let aj = a[j] as f32;
            q.iter_mut().zip(self.yj(j)).for_each(|(qi, &yi)| *qi -= aj * yi);
        }
        let gamma = (1.0 / rho[k - 1]) / dot(self.yj(k - 1), self.yj(k - 1));
        let gf = gamma as f32;
        q.iter_mut().for_each(|v| *v *= gf);
        for j in 0..k {
            let b = rho[j] * dot(self.yj(j), &q);
            let c = (a[j] - b) as f32;
            q.iter_mut().zip(self.sj(j)).for_each(|(qi, &si)| *qi += c * si);
        }
        for (i, v) in q.iter_mut().enumerate() {
            *v = if free(i) { -*v } else { 0.0 };
        }
        q
    }

    /// The trial point of the current line search: clamp(x + α·d, 0, 1).
    pub fn trial(&self, x: &[f32], d: &[f32]) -> Vec<f32> {
        let a = self.alpha as f32;
        x.iter().zip(d).map(|(&xi, &di)| (xi + a * di).clamp(0.0, 1.0)).collect()
    }

    /// Record the evaluation of the iterate `x` itself (a scale's first step).
    pub fn start(&mut self, loss: f64, grad: &[f32]) {
        self.f = loss;
        self.g = grad.to_vec();
        self.trials = 0;
        self.alpha = 1.0;
    }

    /// Judge trial `xt` (loss `loss`, gradient `grad`) from iterate `x`: on acceptance `x`
    /// becomes `xt` and the history takes the pair.
    pub fn judge(&mut self, x: &mut Vec<f32>, xt: Vec<f32>, loss: f64, grad: &[f32]) -> Outcome {
        let step: Vec<f32> = xt.iter().zip(x.iter()).map(|(&a, &b)| a - b).collect();
        let slope = dot(&self.g, &step); // gᵀ(x(α) − x), negative for a descent trial
        if loss.is_finite() && loss <= self.f + C1 * slope {
            let y: Vec<f32> = grad.iter().zip(&self.g).map(|(&a, &b)| a - b).collect();
            let (sy, yy) = (dot(&step, &y), dot(&y, &y));
            if sy > 1e-10 * yy && sy > 0.0 {
                if self.pairs() == self.memory {
                    // Drop the oldest pair: shift the others down one vector.
                    self.s.copy_within(self.n.., 0);
                    self.y.copy_within(self.n.., 0);
                    self.s.truncate(self.s.len() - self.n);
                    self.y.truncate(self.y.len() - self.n);
                }
                // The whole history at once, the first time: growing by doubling would
                // hold up to twice the pairs (and both buffers while it moves them).
                let full = self.memory * self.n;
                if self.s.capacity() < full {
                    self.s.reserve_exact(full - self.s.len());
                    self.y.reserve_exact(full - self.y.len());
                }
                self.s.extend_from_slice(&step);
                self.y.extend_from_slice(&y);
            }
            *x = xt;
            self.start(loss, grad);
            return Outcome::Accepted;
        }
        self.trials += 1;
        // The minimizer of the quadratic through f (at 0), the slope along the path (its
        // value at α, per unit α) and the trial's loss, clipped to [0.1, 0.5]·α; a
        // non-finite loss halves α.
        let a = self.alpha;
        let d0 = slope / a;
        let next = if loss.is_finite() && d0 < 0.0 {
            let denom = 2.0 * (loss - self.f - d0 * a);
            if denom > 0.0 { (-d0 * a * a / denom).clamp(0.1 * a, 0.5 * a) } else { 0.5 * a }
        } else {
            0.5 * a
        };
        self.alpha = next;
        if self.trials >= MAX_TRIALS && self.pairs() > 0 {
            // The quasi-Newton direction found no decrease: forget the history, restart from
            // steepest descent at the same iterate.
            self.s.clear();
            self.y.clear();
            self.trials = 0;
            self.alpha = 1.0;
        }
        Outcome::Rejected
    }

    /// Bytes of the state at `n` floats a vector and `memory` pairs, for the memory estimate:
    /// the history, the gradient at the iterate, the direction, the trial point, and the
    /// step and gradient change a judged trial computes.
    pub fn bytes(n: usize, memory: usize) -> usize {
        (2 * memory + 5) * n * 4
    }
}
