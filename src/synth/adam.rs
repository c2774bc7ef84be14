//! Adam with a step schedule and a box clamp, over the flat texel vector.

/// Adam's state; the moments are what a checkpoint stores.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
    /// Updates done so far (for bias correction).
    pub t: u64,
}

impl Adam {
    pub fn new(n: usize) -> Adam {
        // Keras' defaults, which the reference code uses.
        Adam { beta1: 0.9, beta2: 0.999, eps: 1e-7, m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// One update of `x` with gradient `g` and learning rate `lr`, then clamp to [lo, hi].
    pub fn step(&mut self, x: &mut [f32], g: &[f32], lr: f64, lo: f32, hi: f32) {
        let lr_t = self.begin_step(lr);
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let eps = self.eps as f32;
        for (((xi, &gi), mi), vi) in x.iter_mut().zip(g).zip(&mut self.m).zip(&mut self.v) {
            *mi = b1 * *mi + (1.0 - b1) * gi;
            *vi = b2 * *vi + (1.0 - b2) * gi * gi;
            *xi = (*xi - lr_t * *mi / (vi.sqrt() + eps)).clamp(lo, hi);
        }
    }
}

impl Adam {
    /// Count one more update and return its bias-corrected learning rate (the GPU engine runs
    /// the update itself with this, so both engines use the same coefficient bits).
    pub fn begin_step(&mut self, lr: f64) -> f32 {
        self.t += 1;
        let c1 = 1.0 - self.beta1.powi(self.t as i32);
        let c2 = 1.0 - self.beta2.powi(self.t as i32);
        // Keras form: lr_t = lr·sqrt(1−β2^t)/(1−β1^t), x −= lr_t·m/(sqrt(v)+ε).
        (lr * c2.sqrt() / c1) as f32
    }
}

/// The reference code's milestones: a single-scale run halves its rate after steps 200 and 400
/// (`--milestones`' default; a run of several scales has `pyramid::FINEST_MILESTONES`).
pub const REFERENCE_MILESTONES: [usize; 2] = [200, 400];

/// The learning rate at (0-based) step `step`: `lr` halved after each milestone passed.
pub fn scheduled_lr(lr: f64, milestones: &[usize], step: usize) -> f64 {
    lr * 0.5f64.powi(milestones.iter().filter(|&&m| step >= m).count() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn schedule_halves_after_milestones() {
        assert_eq!(scheduled_lr(0.1, &[200, 400], 0), 0.1);
        assert_eq!(scheduled_lr(0.1, &[200, 400], 199), 0.1);
        assert_eq!(scheduled_lr(0.1, &[200, 400], 200), 0.05);
        assert_eq!(scheduled_lr(0.1, &[200, 400], 450), 0.025);
    }
    #[test]
    fn adam_minimizes_a_quadratic_and_clamps() {
        let mut x = vec![0.9f32, 0.1];
        let mut a = Adam::new(2);
        for _ in 0..500 {
            let g = vec![2.0 * (x[0] - 0.3), 2.0 * (x[1] + 5.0)];
            a.step(&mut x, &g, 0.01, 0.0, 1.0);
        }
        assert!((x[0] - 0.3).abs() < 1e-2, "{x:?}");
        assert_eq!(x[1], 0.0);
    }
}
