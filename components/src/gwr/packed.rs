//! The batched search's own AVX2 + FMA kernel: neurons packed once into
//! panels of [`NR`] (value k of the panel's 16 neurons side by side), and a
//! 6 x 16 register tile of dot products (12 accumulators) whose estimates
//! `||q||^2 + ||w||^2 - 2 q.w` are compared with each query's worst
//! candidate as the tile leaves the registers: no product matrix is
//! written or read back. The padded lanes of the last panel have an
//! infinite norm, so they never become candidates.

/// Neurons a panel.
pub const NR: usize = 16;
/// Queries a register tile.
pub const MR: usize = 6;

/// Neurons packed in panels of [`NR`], and their squared norms (infinite
/// in the padded lanes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panels {
    dim: usize,
    values: Vec<f32>,
    norms: Vec<f32>,
}

impl Panels {
    /// Empty panels for vectors of `dim` values.
    pub fn new(dim: usize) -> Panels {
        Panels {
            dim,
            values: Vec::new(),
            norms: Vec::new(),
        }
    }

    /// Neuron slots (a multiple of [`NR`]).
    pub fn slots(&self) -> usize {
        self.norms.len()
    }

    /// Sets neuron `i` (growing the panels as needed) to `v` with squared
    /// norm `norm`.
    pub fn set(&mut self, i: usize, v: &[f32], norm: f32) {
        let p = self.dim;
        while i >= self.slots() {
            self.values.resize(self.values.len() + p * NR, 0.0);
            self.norms.resize(self.norms.len() + NR, f32::INFINITY);
        }
        let (panel, lane) = (i / NR, i % NR);
        let base = panel * p * NR;
        for (k, &x) in v.iter().enumerate() {
            self.values[base + k * NR + lane] = x;
        }
        self.norms[i] = norm;
    }

    /// Panels.
    pub fn panels(&self) -> usize {
        self.norms.len() / NR
    }

    /// The estimates of `m` (at most [`MR`]) queries against one panel,
    /// and for each query the lanes whose estimate is below its `worst`
    /// (bit l for lane l).
    ///
    /// # Safety
    /// The running CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub unsafe fn tile(
        &self,
        q: &[f32],
        m: usize,
        panel: usize,
        qn: &[f32],
        worst: &[f32; MR],
    ) -> ([[f32; NR]; MR], [u32; MR]) {
        use std::arch::x86_64::*;
        let p = self.dim;
        let w = &self.values[panel * p * NR..(panel + 1) * p * NR];
        let mut acc = [[_mm256_setzero_ps(); 2]; MR];
        // Rows past `m` repeat the last query (their results are unused).
        let rows: [usize; MR] = std::array::from_fn(|r| r.min(m - 1) * p);
        assert!(q.len() >= m * p && qn.len() >= m);
        for k in 0..p {
            // SAFETY: k * NR + 16 <= p * NR = w.len(); rows[r] + k < m * p.
            unsafe {
                let w0 = _mm256_loadu_ps(w.as_ptr().add(k * NR));
                let w1 = _mm256_loadu_ps(w.as_ptr().add(k * NR + 8));
                for r in 0..MR {
                    let b = _mm256_broadcast_ss(&*q.as_ptr().add(rows[r] + k));
                    acc[r][0] = _mm256_fmadd_ps(b, w0, acc[r][0]);
                    acc[r][1] = _mm256_fmadd_ps(b, w1, acc[r][1]);
                }
            }
        }
        let norms = &self.norms[panel * NR..(panel + 1) * NR];
        let mut keys = [[0.0f32; NR]; MR];
        let mut masks = [0u32; MR];
        // SAFETY: `norms` and each row of `keys` hold 16 values.
        unsafe {
            let n0 = _mm256_loadu_ps(norms.as_ptr());
            let n1 = _mm256_loadu_ps(norms.as_ptr().add(8));
            let two = _mm256_set1_ps(2.0);
            for r in 0..MR {
                let qn = _mm256_set1_ps(qn[r.min(m - 1)]);
                let wv = _mm256_set1_ps(worst[r]);
                // (qn + norm) - 2 dot, as the scalar scan computes it.
                let k0 = _mm256_sub_ps(_mm256_add_ps(qn, n0), _mm256_mul_ps(two, acc[r][0]));
                let k1 = _mm256_sub_ps(_mm256_add_ps(qn, n1), _mm256_mul_ps(two, acc[r][1]));
                _mm256_storeu_ps(keys[r].as_mut_ptr(), k0);
                _mm256_storeu_ps(keys[r].as_mut_ptr().add(8), k1);
                let b0 = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(k0, wv)) as u32;
                let b1 = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(k1, wv)) as u32;
                masks[r] = b0 | (b1 << 8);
            }
        }
        (keys, masks)
    }
}
