//! The batched search's own kernels, for AVX2 + FMA and for AVX-512F:
//! neurons packed once into panels of [`NR`] (value k of the panel's 16
//! neurons side by side), and register tiles of dot products (6 x 16 in 12
//! accumulators of 8 lanes; 12 x 32 in 24 accumulators of 16 lanes, its
//! queries packed by tile in [`QueryTiles`]) whose estimates
//! `||q||^2 + ||w||^2 - 2 q.w` are compared with each query's worst
//! candidate as the tile leaves the registers: no product matrix is
//! written or read back. The padded lanes of the last panel have an
//! infinite norm, so they never become candidates. Each lane's dot product
//! is one chain of fused multiply-adds in k order in both, so both give
//! the same estimates, bit for bit. [`Kernel`] names the search's kernels
//! (these two and the portable matrix products of `batch`), and
//! [`Candidates`] is the AVX-512 kernel's branch-free keeping of each
//! query's four best candidates.

/// Candidates a query keeps before their distances are recomputed.
pub const CANDIDATES: usize = 4;

/// The CPU kernels of the batched search, fastest first. Every one finds
/// the same winners with the same distances, bit for bit (tested): they
/// differ only in how the dot products are tiled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// AVX-512F and VL: tiles of 12 queries x 32 neurons (24 accumulators
    /// of 16 lanes), queries packed by tile so that a step reads its twelve
    /// broadcasts from one place.
    Avx512,
    /// AVX2 + FMA: tiles of 6 queries x 16 neurons (12 accumulators of 8
    /// lanes).
    Avx2,
    /// Any CPU: matrix products through the `gemm` crate, then a scan.
    Portable,
}

impl Kernel {
    /// Every kernel, fastest first.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2, Kernel::Portable];

    /// Its name, as `--kernel` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Avx512 => "avx512",
            Kernel::Avx2 => "avx2",
            Kernel::Portable => "portable",
        }
    }

    /// Whether the running CPU can run it.
    pub fn supported(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The names of the kernels the running CPU supports, fastest first
    /// (`avx512, avx2, portable`).
    pub fn supported_names() -> String {
        let names: Vec<&str> = Kernel::ALL
            .into_iter()
            .filter(|k| k.supported())
            .map(Kernel::name)
            .collect();
        names.join(", ")
    }

    /// The fastest kernel the running CPU supports.
    pub fn best() -> Kernel {
        Kernel::ALL
            .into_iter()
            .find(|k| k.supported())
            .unwrap_or(Kernel::Portable)
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;

    fn from_str(s: &str) -> Result<Kernel, String> {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("`{s}` is not a kernel: avx512, avx2 or portable"))
    }
}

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

/// Queries a register tile of the AVX-512 kernel.
pub const MR_WIDE: usize = 12;

/// Queries packed for the AVX-512 kernel, tile by tile: for each tile of
/// [`MR_WIDE`] queries, value k of its queries side by side (a tile short
/// of queries repeats its last one), so that a step of the kernel reads
/// its broadcasts from one place.
#[derive(Clone, Debug, Default)]
pub struct QueryTiles {
    dim: usize,
    values: Vec<f32>,
}

impl QueryTiles {
    /// Makes room for `queries` queries of `dim` values, keeping the
    /// buffer it has (its values are overwritten by `pack`).
    pub fn reserve(&mut self, dim: usize, queries: usize) {
        self.dim = dim;
        let len = queries.div_ceil(MR_WIDE) * MR_WIDE * dim;
        if self.values.len() < len {
            self.values.resize(len, 0.0);
        }
    }

    /// Packs `queries` (whole queries of `dim` values, at most the room
    /// made), returning the tiles filled.
    pub fn pack(&mut self, queries: &[f32]) -> usize {
        let p = self.dim;
        let count = queries.len() / p;
        let tiles = count.div_ceil(MR_WIDE);
        assert!(tiles * MR_WIDE * p <= self.values.len());
        for t in 0..tiles {
            let tile = &mut self.values[t * MR_WIDE * p..(t + 1) * MR_WIDE * p];
            let (steps, _) = tile.as_chunks_mut::<MR_WIDE>();
            for r in 0..MR_WIDE {
                let q = (t * MR_WIDE + r).min(count - 1);
                for (step, &x) in steps.iter_mut().zip(&queries[q * p..(q + 1) * p]) {
                    step[r] = x;
                }
            }
        }
        tiles
    }
}

impl Panels {
    /// The estimates of the [`MR_WIDE`] queries of tile `t` of `queries`
    /// against `PANELS` (1 or 2) panels from `panel`, and for each query
    /// the lanes whose estimate is below its `worst` (bit `16 j + l` for
    /// lane l of the j-th panel). `qn` are the tile's squared norms.
    ///
    /// # Safety
    /// The running CPU must support AVX-512F, AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    pub unsafe fn tile_wide<const PANELS: usize>(
        &self,
        queries: &QueryTiles,
        t: usize,
        panel: usize,
        qn: &[f32; MR_WIDE],
        worst: &[f32; MR_WIDE],
    ) -> ([[[f32; NR]; PANELS]; MR_WIDE], [u32; MR_WIDE]) {
        use std::arch::x86_64::*;
        let p = self.dim;
        assert!(p == queries.dim && (1..=2).contains(&PANELS));
        let q = &queries.values[t * MR_WIDE * p..(t + 1) * MR_WIDE * p];
        let w = &self.values[panel * p * NR..(panel + PANELS) * p * NR];
        let stride = p * NR;
        let mut acc = [[_mm512_setzero_ps(); PANELS]; MR_WIDE];
        for k in 0..p {
            // SAFETY: j * stride + k * NR + 16 <= PANELS * p * NR = w.len();
            // k * MR_WIDE + r < p * MR_WIDE = q.len().
            unsafe {
                let mut wv = [_mm512_setzero_ps(); PANELS];
                for (j, v) in wv.iter_mut().enumerate() {
                    *v = _mm512_loadu_ps(w.as_ptr().add(j * stride + k * NR));
                }
                for (r, row) in acc.iter_mut().enumerate() {
                    let b = _mm512_set1_ps(*q.as_ptr().add(k * MR_WIDE + r));
                    for (a, v) in row.iter_mut().zip(&wv) {
                        *a = _mm512_fmadd_ps(b, *v, *a);
                    }
                }
            }
        }
        let mut keys = [[[0.0f32; NR]; PANELS]; MR_WIDE];
        let mut masks = [0u32; MR_WIDE];
        // SAFETY: each panel's norms and each key row hold 16 values.
        unsafe {
            let two = _mm512_set1_ps(2.0);
            for j in 0..PANELS {
                let n = _mm512_loadu_ps(self.norms.as_ptr().add((panel + j) * NR));
                for r in 0..MR_WIDE {
                    // (qn + norm) - 2 dot, as the scalar scan computes it.
                    let key = _mm512_sub_ps(
                        _mm512_add_ps(_mm512_set1_ps(qn[r]), n),
                        _mm512_mul_ps(two, acc[r][j]),
                    );
                    _mm512_storeu_ps(keys[r][j].as_mut_ptr(), key);
                    let beats = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(key, _mm512_set1_ps(worst[r]));
                    masks[r] |= u32::from(beats) << (NR * j);
                }
            }
        }
        (keys, masks)
    }
}

/// Each query's four best candidates as the AVX-512 kernel keeps them:
/// the estimates, nearest first, and their neurons side by side, so that
/// an offer is a vector insertion without a branch. For the same offers in
/// the same order it keeps what the other kernels keep (the four lowest
/// estimates, an earlier offer ahead of an equal later one).
#[cfg(target_arch = "x86_64")]
#[derive(Default)]
pub struct Candidates {
    keys: Vec<[f32; CANDIDATES]>,
    ids: Vec<[u32; CANDIDATES]>,
}

#[cfg(target_arch = "x86_64")]
impl Candidates {
    /// No candidates yet (infinite estimates) for `count` queries.
    pub fn new(count: usize) -> Candidates {
        let mut candidates = Candidates::default();
        candidates.reset(count);
        candidates
    }

    /// No candidates any more, for `count` queries (the buffers kept).
    pub fn reset(&mut self, count: usize) {
        self.keys.clear();
        self.keys.resize(count, [f32::INFINITY; CANDIDATES]);
        self.ids.clear();
        self.ids.resize(count, [u32::MAX; CANDIDATES]);
    }

    /// Offers each of the `m` queries from `q0` the estimates its mask
    /// marks, lane by lane from the tile's first panel `panel` on (the
    /// order the AVX2 kernel offers them in, so both keep the same
    /// candidates).
    ///
    /// # Safety
    /// The running CPU must support AVX-512F and AVX-512VL.
    #[target_feature(enable = "avx512f,avx512vl")]
    #[inline]
    pub unsafe fn offer_tile<const PANELS: usize>(
        &mut self,
        q0: usize,
        m: usize,
        keys: &[[[f32; NR]; PANELS]; MR_WIDE],
        masks: &[u32; MR_WIDE],
        panel: usize,
    ) {
        use std::arch::x86_64::*;
        for r in 0..m {
            let mut beats = masks[r];
            if beats == 0 {
                continue;
            }
            let (tk, ti) = (&mut self.keys[q0 + r], &mut self.ids[q0 + r]);
            // SAFETY: each of `tk` and `ti` holds four values.
            unsafe {
                let mut k4 = _mm_loadu_ps(tk.as_ptr());
                let mut i4 = _mm_loadu_si128(ti.as_ptr().cast());
                while beats != 0 {
                    let l = beats.trailing_zeros() as usize;
                    beats &= beats - 1;
                    let key = _mm_set1_ps(keys[r][l / NR][l % NR]);
                    let id = _mm_set1_epi32((panel * NR + l) as i32);
                    // The lanes the key beats (a suffix, the candidates
                    // being sorted): it takes the first of them, and each
                    // one after takes the candidate before it.
                    let at = _mm_cmp_ps_mask::<_CMP_LT_OQ>(key, k4);
                    let after = (at << 1) & 0xF;
                    let k_prev = _mm_permute_ps::<0x90>(k4);
                    let i_prev = _mm_shuffle_epi32::<0x90>(i4);
                    k4 = _mm_mask_blend_ps(at, k4, _mm_mask_blend_ps(after, key, k_prev));
                    i4 = _mm_mask_blend_epi32(at, i4, _mm_mask_blend_epi32(after, id, i_prev));
                }
                _mm_storeu_ps(tk.as_mut_ptr(), k4);
                _mm_storeu_si128(ti.as_mut_ptr().cast(), i4);
            }
        }
    }

    /// Query `q`'s worst candidate's estimate.
    pub fn worst(&self, q: usize) -> f32 {
        self.keys[q][CANDIDATES - 1]
    }

    /// Each query's candidates' neurons, nearest first (`u32::MAX` where
    /// fewer than four were offered).
    pub fn neurons(&self) -> &[[u32; CANDIDATES]] {
        &self.ids
    }
}
