//! Batched best-matching-unit search: many queries against one network, as
//! inference, labelling a data set or a large network's training needs it.
//!
//! Both distances that compare one vector per neuron reduce to a plain
//! squared Euclidean distance on prepared vectors:
//!
//! - `weighted-sum-norm` (the reference code): || sum_k a_k (W_k - G_k) ||
//!   = || w~ - g~ || with w~ = sum_k a_k W_k and g~ = sum_k a_k G_k
//!   (dim values per neuron, whatever K);
//! - `squared-rows` (the paper's eq. 2): sum_k a_k ||W_k - G_k||^2
//!   = || w' - g' ||^2 with w' = (sqrt a_k W_k)_k concatenated ((K+1) dim).
//!
//! (`sum-of-norms` needs one norm per row and is not batched.) The search
//! then computes ||x||^2 + ||w||^2 - 2 x.w by one of three [`Kernel`]s, the
//! fastest the CPU supports unless one is asked for: on AVX-512F and on
//! AVX2 + FMA its own register kernels ([`super::packed`]: the neurons
//! packed once in panels of 16, tiles of 12 x 32 or 6 x 16 dot products
//! over blocks of 192 queries and 8 panels that stay in L2, and each tile's
//! estimates compared with its queries' worst candidates as it leaves the
//! registers, a mask of the lanes that beat it, no product matrix in
//! memory); elsewhere matrix products through the `gemm` crate (blocks of
//! 256 queries against 512 neurons), each block then scanned eight
//! estimates at a time. It keeps each query's four nearest candidates and
//! recomputes their distances directly (no cancellation), so that the
//! winners are those of the direct search except where two candidates lie
//! within the dot-product form's rounding of each other; ties go to the
//! lower index, as in the direct search. The three kernels give the same
//! results, bit for bit.

use super::kernel::{Winners, squared_euclidean};
#[cfg(target_arch = "x86_64")]
use super::packed::Candidates;
pub use super::packed::Kernel;
use super::packed::{CANDIDATES, MR, MR_WIDE, NR, Panels, QueryTiles};
use crate::params::Distance;

/// Estimates compared with a query's worst candidate at a time.
const LANES: usize = 8;
/// Queries per matrix product of the portable kernel.
const GEMM_QUERIES: usize = 256;
/// Queries a part of a batch split across threads: whole tiles of both
/// register kernels (22 of 12 queries, 44 of 6), so that no part but a
/// batch's last ends in a short tile.
pub const TASK_QUERIES: usize = 264;
/// Neurons per matrix product (the products of a block, 256 x 512 floats,
/// stay in L2 for the scan).
const GEMM_NEURONS: usize = 512;

/// Queries a block of the packed kernel (with a block of panels, within
/// L2).
const PACKED_QUERIES: usize = 192;
/// Panels of 16 neurons a block of the packed kernel.
const PACKED_PANELS: usize = 8;

/// Why a network cannot be searched in batches.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BatchError {
    /// `sum-of-norms` takes one norm per context row.
    #[error("the sum-of-norms distance is not batched (one norm per context row)")]
    SumOfNorms,
    /// Fewer than two neurons.
    #[error("a batched search needs two neurons or more, not {0}")]
    TooFew(usize),
    /// A query of the wrong length.
    #[error("queries have {expected} values each, not {got}")]
    QueryLength {
        /// Values a query needs.
        expected: usize,
        /// Values it has.
        got: usize,
    },
    /// An output buffer of the wrong length.
    #[error("{queries} queries need {queries} winners, not {got}")]
    OutLength {
        /// Queries searched.
        queries: usize,
        /// Winners the buffer holds.
        got: usize,
    },
    /// A kernel the running CPU cannot run.
    #[error(
        "this CPU cannot run the {0} kernel of the batched search (it runs {runs})",
        runs = Kernel::supported_names()
    )]
    Unsupported(Kernel),
}

/// How raw neurons and queries (K + 1 rows of dim) become the prepared
/// vectors that every back-end of the batched search compares with a plain
/// squared Euclidean distance.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    dim: usize,
    alphas: Vec<f32>,
    distance: Distance,
    len: usize,
}

impl Layout {
    /// The layout for neurons of `alphas.len()` rows of `dim` under
    /// `distance` (`sum-of-norms` is refused).
    pub fn new(dim: usize, alphas: &[f32], distance: Distance) -> Result<Layout, BatchError> {
        if distance == Distance::SumOfNorms {
            return Err(BatchError::SumOfNorms);
        }
        let len = match distance {
            Distance::SquaredRows => alphas.len() * dim,
            _ => dim,
        };
        Ok(Layout {
            dim,
            alphas: alphas.to_vec(),
            distance,
            len,
        })
    }

    /// Values of one prepared vector.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether a prepared vector is empty (a zero dimension).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Values of one raw query or neuron: K + 1 rows of dim.
    pub fn raw_len(&self) -> usize {
        self.alphas.len() * self.dim
    }

    /// Whether the search reports the squared prepared distance (the
    /// paper's squared-rows measure) rather than its square root.
    pub fn squared(&self) -> bool {
        self.distance == Distance::SquaredRows
    }

    /// Prepares a raw vector (K + 1 rows of dim) into `out` (`len` values).
    pub fn prepare_into(&self, raw: &[f32], out: &mut [f32]) {
        out.fill(0.0);
        match self.distance {
            Distance::SquaredRows => {
                for (k, &a) in self.alphas.iter().enumerate() {
                    let s = a.sqrt();
                    for d in 0..self.dim {
                        out[k * self.dim + d] = s * raw[k * self.dim + d];
                    }
                }
            }
            // The collapsed rows, as the sequential search keeps them.
            _ => super::kernel::collapse(raw, &self.alphas, self.dim, &mut out[..self.dim]),
        }
    }

    /// Prepares raw vectors (each K + 1 rows of dim, back to back).
    pub fn prepare(&self, raw: &[f32]) -> Result<Vec<f32>, BatchError> {
        let n = self.raw_len();
        if n == 0 || !raw.len().is_multiple_of(n) {
            return Err(BatchError::QueryLength {
                expected: n,
                got: raw.len() % n.max(1),
            });
        }
        let count = raw.len() / n;
        let mut out = vec![0.0; count * self.len];
        for (q, r) in out
            .chunks_exact_mut(self.len.max(1))
            .zip(raw.chunks_exact(n))
        {
            self.prepare_into(r, q);
        }
        Ok(out)
    }
}

/// A network's neurons prepared for batched search (f32).
#[derive(Clone, Debug, PartialEq)]
pub struct BatchIndex {
    layout: Layout,
    /// Prepared length (dim, or rows x dim).
    padded: usize,
    neurons: usize,
    /// Prepared vectors, `padded` values each, neuron by neuron.
    vectors: Vec<f32>,
    /// Their squared norms.
    norms: Vec<f32>,
    /// The same, packed for the AVX2 and AVX-512 kernels.
    panels: Panels,
    /// The kernel that searches.
    kernel: Kernel,
}

impl BatchIndex {
    /// Prepares `weights` (each neuron `alphas.len()` rows of `dim`).
    pub fn new(
        weights: &[f32],
        dim: usize,
        alphas: &[f32],
        distance: Distance,
    ) -> Result<BatchIndex, BatchError> {
        let layout = Layout::new(dim, alphas, distance)?;
        let raw = layout.raw_len();
        let neurons = weights.len() / raw.max(1);
        if neurons < 2 {
            return Err(BatchError::TooFew(neurons));
        }
        let padded = layout.len();
        let mut index = BatchIndex {
            layout,
            padded,
            neurons,
            vectors: vec![0.0; neurons * padded],
            norms: vec![0.0; neurons],
            panels: Panels::new(padded),
            kernel: Kernel::best(),
        };
        for (i, w) in weights.chunks_exact(raw).enumerate() {
            index.set(i, w);
        }
        Ok(index)
    }

    /// The same index searched by `kernel` instead of the fastest one
    /// this CPU supports (which [`BatchIndex::new`] picks).
    pub fn with_kernel(mut self, kernel: Kernel) -> Result<BatchIndex, BatchError> {
        if !kernel.supported() {
            return Err(BatchError::Unsupported(kernel));
        }
        self.kernel = kernel;
        Ok(self)
    }

    /// The kernel that searches it.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The preparation of its vectors.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Neurons.
    pub fn len(&self) -> usize {
        self.neurons
    }

    /// Whether there are none (never, once built).
    pub fn is_empty(&self) -> bool {
        self.neurons == 0
    }

    /// Values of one prepared query (what [`BatchIndex::prepare`] writes).
    pub fn query_len(&self) -> usize {
        self.padded
    }

    /// Values of one raw query or neuron: K + 1 rows of dim.
    pub fn raw_len(&self) -> usize {
        self.layout.raw_len()
    }

    /// Replaces neuron `i`'s rows (an incremental update after a training
    /// step changed it).
    pub fn set(&mut self, i: usize, raw: &[f32]) {
        let p = self.padded;
        let mut v = vec![0.0; p];
        self.layout.prepare_into(raw, &mut v);
        self.norms[i] = v.iter().map(|x| x * x).sum();
        self.vectors[i * p..(i + 1) * p].copy_from_slice(&v);
        self.panels.set(i, &v, self.norms[i]);
    }

    /// Appends a neuron (its K + 1 rows), as an insertion adds one.
    pub fn push(&mut self, raw: &[f32]) {
        let i = self.neurons;
        self.neurons += 1;
        self.norms.push(0.0);
        self.vectors.resize(self.neurons * self.padded, 0.0);
        self.set(i, raw);
    }

    /// Prepares raw queries (each K + 1 rows of dim, back to back) for
    /// [`BatchIndex::search`].
    pub fn prepare(&self, raw: &[f32]) -> Result<Vec<f32>, BatchError> {
        self.layout.prepare(raw)
    }

    /// The winners of each prepared query in `queries` (one thread; split
    /// the batch across threads for more), by the index's kernel.
    pub fn search(&self, queries: &[f32]) -> Result<Vec<Winners<f32>>, BatchError> {
        let mut out = vec![Winners::default(); queries.len() / self.padded];
        self.search_into(queries, &mut out)?;
        Ok(out)
    }

    /// [`BatchIndex::search`] into `out`, one query's winners a value
    /// (`out` as long as `queries` has queries). The search's working
    /// buffers are the calling thread's, kept from one search to the
    /// next: once a thread has searched a batch this large, searching
    /// allocates nothing.
    pub fn search_into(&self, queries: &[f32], out: &mut [Winners<f32>]) -> Result<(), BatchError> {
        self.check_queries(queries)?;
        let count = queries.len() / self.padded;
        if out.len() != count {
            return Err(BatchError::OutLength {
                queries: count,
                got: out.len(),
            });
        }
        let mut scratch = SCRATCH.with(|s| s.take());
        match self.kernel {
            // SAFETY: `with_kernel` and `new` take only a kernel the
            // running CPU supports: AVX-512F, AVX-512VL, AVX2 and FMA for
            // this one.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { search_avx512(self, queries, &mut scratch, out) },
            // SAFETY: as above, AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { search_avx2(self, queries, &mut scratch, out) },
            _ => search_inline(self, queries, &mut scratch, out),
        }
        SCRATCH.with(|s| s.replace(scratch));
        Ok(())
    }

    /// Whether `queries` holds whole prepared queries.
    fn check_queries(&self, queries: &[f32]) -> Result<(), BatchError> {
        if queries.len().is_multiple_of(self.padded) {
            Ok(())
        } else {
            Err(BatchError::QueryLength {
                expected: self.padded,
                got: queries.len() % self.padded,
            })
        }
    }

    /// The distance of prepared query `q` to neuron `i`, computed directly
    /// (inlined, so that the search's AVX2 + FMA build computes it with
    /// the FMA instruction rather than a library call per value).
    #[inline(always)]
    fn exact(&self, q: &[f32], i: usize) -> f32 {
        let key = squared_euclidean(q, &self.vectors[i * self.padded..(i + 1) * self.padded]);
        if self.layout.squared() {
            key
        } else {
            key.sqrt()
        }
    }
}

/// A query's best candidates so far (estimated squared distance, index),
/// nearest first.
#[derive(Clone, Copy)]
struct Top([(f32, u32); CANDIDATES]);

impl Top {
    const EMPTY: Top = Top([(f32::INFINITY, u32::MAX); CANDIDATES]);

    /// Each query's candidates' neurons, as [`finish`] takes them.
    fn neurons(top: &[Top], out: &mut Vec<[u32; CANDIDATES]>) {
        out.clear();
        out.extend(top.iter().map(|t| t.0.map(|(_, i)| i)));
    }

    #[inline(always)]
    fn offer(&mut self, key: f32, i: u32) {
        if key < self.0[CANDIDATES - 1].0 {
            let mut at = CANDIDATES - 1;
            while at > 0 && key < self.0[at - 1].0 {
                self.0[at] = self.0[at - 1];
                at -= 1;
            }
            self.0[at] = (key, i);
        }
    }
}

/// A thread's working buffers of the search, kept between searches.
#[derive(Default)]
struct Scratch {
    /// `p` zeros, what a query's norm is its distance to.
    zeros: Vec<f32>,
    /// The queries' squared norms.
    qnorm: Vec<f32>,
    /// Each query's candidates (the portable and AVX2 kernels).
    top: Vec<Top>,
    /// The same, the AVX-512 kernel's.
    #[cfg(target_arch = "x86_64")]
    candidates: Candidates,
    /// The AVX-512 kernel's packed queries. A fresh buffer (192 queries of
    /// 200 values, 150 KB) was a fresh mapping every search, its pages
    /// faulted in and cleared by the kernel each time.
    #[cfg(target_arch = "x86_64")]
    tiles: QueryTiles,
    /// The candidates' neurons, as [`finish`] takes them.
    neurons: Vec<[u32; CANDIDATES]>,
    /// A block's products (the portable kernel).
    products: Vec<f32>,
}

thread_local! {
    /// The search's buffers, one set a thread.
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

impl Scratch {
    /// Each query's candidates emptied for `count` queries.
    fn reset_top(&mut self, count: usize) {
        self.top.clear();
        self.top.resize(count, Top::EMPTY);
    }
}

/// The squared norms of `queries` (`p` values each) into `scratch.qnorm`,
/// by the SIMD kernel (a loop, not a closure, so that it is built with the
/// caller's features).
#[inline(always)]
fn query_norms(queries: &[f32], p: usize, scratch: &mut Scratch) {
    scratch.zeros.clear();
    scratch.zeros.resize(p, 0.0);
    scratch.qnorm.clear();
    for q in queries.chunks_exact(p) {
        scratch.qnorm.push(squared_euclidean(q, &scratch.zeros));
    }
}

#[inline(always)]
fn search_inline(
    index: &BatchIndex,
    queries: &[f32],
    scratch: &mut Scratch,
    winners: &mut [Winners<f32>],
) {
    let p = index.padded;
    let count = queries.len() / p;
    let n = index.neurons;
    query_norms(queries, p, scratch);
    scratch.reset_top(count);
    scratch.products.resize(GEMM_QUERIES * GEMM_NEURONS, 0.0);
    let (qnorm, top, out) = (&scratch.qnorm, &mut scratch.top, &mut scratch.products);
    for q0 in (0..count).step_by(GEMM_QUERIES) {
        let m = GEMM_QUERIES.min(count - q0);
        for n0 in (0..n).step_by(GEMM_NEURONS) {
            let nn = GEMM_NEURONS.min(n - n0);
            products(&queries[q0 * p..], &index.vectors[n0 * p..], m, nn, p, out);
            let norms = &index.norms[n0..n0 + nn];
            for i in 0..m {
                scan(
                    &out[i * nn..(i + 1) * nn],
                    norms,
                    qnorm[q0 + i],
                    n0,
                    &mut top[q0 + i],
                );
            }
        }
    }
    Top::neurons(top, &mut scratch.neurons);
    finish(index, queries, &scratch.neurons, winners);
}

/// Each query's winners from its candidates' neurons (`neurons`, a
/// query's four, unfilled ones `u32::MAX`): their distances recomputed
/// directly, the nearest first, ties to the lower index.
#[inline(always)]
fn finish(
    index: &BatchIndex,
    queries: &[f32],
    neurons: &[[u32; CANDIDATES]],
    out: &mut [Winners<f32>],
) {
    // Loops rather than closures: a closure is compiled without the
    // caller's AVX2 + FMA, and `exact` would call a library FMA per value.
    let p = index.padded;
    for ((qi, ids), out) in neurons.iter().enumerate().zip(out) {
        let q = &queries[qi * p..(qi + 1) * p];
        let mut exact = [(f32::INFINITY, u32::MAX); CANDIDATES];
        let mut found = 0;
        for &i in ids {
            if (i as usize) < index.neurons {
                exact[found] = (index.exact(q, i as usize), i);
                found += 1;
            }
        }
        if found < 2 {
            // Only where the estimates were not numbers (a query of NaN).
            for (i, e) in exact.iter_mut().take(2).enumerate() {
                *e = (index.exact(q, i), i as u32);
            }
            found = 2;
        }
        let exact = &mut exact[..found];
        exact.sort_by(|a, b| {
            a.0.partial_cmp(&b.0)
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.1.cmp(&b.1))
        });
        *out = Winners {
            b: exact[0].1,
            s: exact[1].1,
            d_b: exact[0].0,
            d_s: exact[1].0,
        };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn search_avx2(
    index: &BatchIndex,
    queries: &[f32],
    scratch: &mut Scratch,
    winners: &mut [Winners<f32>],
) {
    let p = index.padded;
    let count = queries.len() / p;
    query_norms(queries, p, scratch);
    scratch.reset_top(count);
    let (qnorm, top) = (&scratch.qnorm, &mut scratch.top);
    let panels = index.panels.panels();
    // Blocks of queries and of panels that fit L2 together.
    for qb in (0..count).step_by(PACKED_QUERIES) {
        let qe = (qb + PACKED_QUERIES).min(count);
        for pb in (0..panels).step_by(PACKED_PANELS) {
            let pe = (pb + PACKED_PANELS).min(panels);
            let mut q0 = qb;
            while q0 < qe {
                let m = MR.min(qe - q0);
                for panel in pb..pe {
                    let worst: [f32; MR] =
                        std::array::from_fn(|r| top[q0 + r.min(m - 1)].0[CANDIDATES - 1].0);
                    // SAFETY: AVX2 and FMA (this function's features); the
                    // tile reads `m` queries from `q0`, inside `queries`.
                    let (keys, masks) = unsafe {
                        index
                            .panels
                            .tile(&queries[q0 * p..], m, panel, &qnorm[q0..q0 + m], &worst)
                    };
                    for r in 0..m {
                        let mut beats = masks[r];
                        while beats != 0 {
                            let l = beats.trailing_zeros() as usize;
                            beats &= beats - 1;
                            top[q0 + r].offer(keys[r][l], (panel * NR + l) as u32);
                        }
                    }
                }
                q0 += m;
            }
        }
    }
    Top::neurons(top, &mut scratch.neurons);
    finish(index, queries, &scratch.neurons, winners);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn search_avx512(
    index: &BatchIndex,
    queries: &[f32],
    scratch: &mut Scratch,
    winners: &mut [Winners<f32>],
) {
    let p = index.padded;
    let count = queries.len() / p;
    query_norms(queries, p, scratch);
    scratch.candidates.reset(count);
    let (qnorm, top, tiles) = (&scratch.qnorm, &mut scratch.candidates, &mut scratch.tiles);
    let panels = index.panels.panels();
    tiles.reserve(p, PACKED_QUERIES.min(count));
    for qb in (0..count).step_by(PACKED_QUERIES) {
        let qe = (qb + PACKED_QUERIES).min(count);
        let filled = tiles.pack(&queries[qb * p..qe * p]);
        for pb in (0..panels).step_by(PACKED_PANELS) {
            let pe = (pb + PACKED_PANELS).min(panels);
            for t in 0..filled {
                let q0 = qb + t * MR_WIDE;
                let m = MR_WIDE.min(qe - q0);
                let mut qn = [0.0f32; MR_WIDE];
                for (r, n) in qn.iter_mut().enumerate() {
                    *n = qnorm[q0 + r.min(m - 1)];
                }
                let mut panel = pb;
                while panel < pe {
                    let mut worst = [0.0f32; MR_WIDE];
                    for (r, w) in worst.iter_mut().enumerate() {
                        *w = top.worst(q0 + r.min(m - 1));
                    }
                    // SAFETY: AVX-512F, AVX-512VL, AVX2 and FMA (this
                    // function's features); the panels read are below
                    // `panels`.
                    let step = unsafe {
                        if panel + 2 <= pe {
                            let (keys, masks) =
                                index.panels.tile_wide::<2>(tiles, t, panel, &qn, &worst);
                            top.offer_tile(q0, m, &keys, &masks, panel);
                            2
                        } else {
                            let (keys, masks) =
                                index.panels.tile_wide::<1>(tiles, t, panel, &qn, &worst);
                            top.offer_tile(q0, m, &keys, &masks, panel);
                            1
                        }
                    };
                    panel += step;
                }
            }
        }
    }
    finish(index, queries, top.neurons(), winners);
}

/// `out[i * n + j] = q_i . w_j` for `m` queries `q` and `n` neurons `w`
/// (`p` values each, back to back), by the `gemm` crate on one thread.
fn products(q: &[f32], w: &[f32], m: usize, n: usize, p: usize, out: &mut [f32]) {
    assert!(q.len() >= m * p && w.len() >= n * p && out.len() >= m * n);
    // SAFETY: the asserts above keep every element gemm reads (rows of `q`,
    // columns `w_j` of the right-hand side, stride `p`) and writes (`out`,
    // `m` rows of `n`) inside the slices; `read_dst` is false, so `out`'s
    // contents are not read.
    unsafe {
        gemm::gemm(
            m,
            n,
            p,
            out.as_mut_ptr(),
            1,
            n as isize,
            false,
            q.as_ptr(),
            1,
            p as isize,
            w.as_ptr(),
            p as isize,
            1,
            0.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// Offers a query's estimated distances `qn + norm_j - 2 dot_j` to its
/// candidates, eight at a time: a block none of whose lanes beats the worst
/// candidate is passed over without a branch per lane.
#[inline(always)]
fn scan(dots: &[f32], norms: &[f32], qn: f32, base: usize, top: &mut Top) {
    let mut worst = top.0[CANDIDATES - 1].0;
    let (blocks, rest) = dots.as_chunks::<LANES>();
    let (nblocks, nrest) = norms.as_chunks::<LANES>();
    for (b, (d, w)) in blocks.iter().zip(nblocks).enumerate() {
        let key: [f32; LANES] = std::array::from_fn(|l| qn + w[l] - 2.0 * d[l]);
        let beats = key.iter().fold(false, |any, &k| any | (k < worst));
        if beats {
            for (l, &k) in key.iter().enumerate() {
                top.offer(k, (base + b * LANES + l) as u32);
            }
            worst = top.0[CANDIDATES - 1].0;
        }
    }
    let at = blocks.len() * LANES;
    for (l, (&d, &w)) in rest.iter().zip(nrest).enumerate() {
        top.offer(qn + w - 2.0 * d, (base + at + l) as u32);
    }
}

#[cfg(test)]
mod tests {
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::{Rng, SeedableRng};

    use super::*;
    use crate::search::kernel::winners;

    /// `n` values uniform in [-1, 1).
    fn random(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
        (0..n)
            .map(|_| (2.0 * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64) - 1.0) as f32)
            .collect()
    }

    /// The Gamma-GWR's decaying context weights, normalised.
    fn alphas(rows: usize) -> Vec<f32> {
        let raw: Vec<f32> = (0..rows).map(|k| (-(k as f32)).exp()).collect();
        let sum: f32 = raw.iter().sum();
        raw.iter().map(|a| a / sum).collect()
    }

    #[test]
    fn batched_winners_match_the_direct_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut compared = 0;
        for &(neurons, dim, rows, queries) in &[
            (2, 2, 1, 5),
            (3, 200, 1, 9),
            (458, 200, 1, 33),
            (101, 7, 3, 17),
            (64, 200, 6, 10),
            (1000, 16, 11, 21),
            (300, 40, 1, 250),
        ] {
            for distance in [Distance::WeightedSumNorm, Distance::SquaredRows] {
                let a = alphas(rows);
                let w = random(neurons * rows * dim, &mut rng);
                let raw = random(queries * rows * dim, &mut rng);
                let index = BatchIndex::new(&w, dim, &a, distance).expect("index");
                let prepared = index.prepare(&raw).expect("queries");
                let got = index.search(&prepared).expect("search");
                assert_eq!(got.len(), queries);
                // Every kernel this CPU runs finds the same, bit for bit.
                for kernel in Kernel::ALL.into_iter().filter(|k| k.supported()) {
                    let other = index.clone().with_kernel(kernel).expect("kernel");
                    let found = other.search(&prepared).expect("search");
                    for (g, o) in got.iter().zip(&found) {
                        assert_eq!(
                            (g.b, g.s, g.d_b.to_bits(), g.d_s.to_bits()),
                            (o.b, o.s, o.d_b.to_bits(), o.d_s.to_bits()),
                            "{kernel} against {}: {neurons} neurons, {queries} queries",
                            index.kernel()
                        );
                    }
                }
                for (q, g) in raw.chunks_exact(rows * dim).zip(&got) {
                    let want = winners(&w, dim, q, &a, distance);
                    let rel = |x: f32, y: f32| (x - y).abs() / y.abs().max(1e-6);
                    assert!(
                        rel(g.d_b, want.d_b) < 1e-5,
                        "{distance:?}: {g:?} vs {want:?}"
                    );
                    assert!(
                        rel(g.d_s, want.d_s) < 1e-5,
                        "{distance:?}: {g:?} vs {want:?}"
                    );
                    // Same units unless their distances tie to within rounding.
                    if g.b != want.b {
                        assert!(rel(want.d_b, want.d_s) < 1e-5, "{g:?} vs {want:?}");
                    }
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 2 * (5 + 9 + 33 + 17 + 10 + 21 + 250));
    }
    #[test]
    fn an_updated_neuron_is_searched_as_a_fresh_index_would() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (dim, rows) = (24, 3);
        let a = alphas(rows);
        let mut w = random(50 * rows * dim, &mut rng);
        let mut index = BatchIndex::new(&w, dim, &a, Distance::WeightedSumNorm).expect("index");
        let raw = random(12 * rows * dim, &mut rng);
        // Move neuron 7 onto the first query: it must win that query.
        w[7 * rows * dim..8 * rows * dim].copy_from_slice(&raw[..rows * dim]);
        index.set(7, &raw[..rows * dim]);
        let fresh = BatchIndex::new(&w, dim, &a, Distance::WeightedSumNorm).expect("index");
        assert_eq!(index, fresh);
        let got = index
            .search(&index.prepare(&raw).expect("queries"))
            .expect("search");
        assert_eq!(got[0].b, 7);
        assert!(got[0].d_b < 1e-3);
    }
    #[test]
    fn what_cannot_be_batched_is_refused() {
        let w = vec![0.0f32; 40];
        assert_eq!(
            BatchIndex::new(&w, 2, &[1.0], Distance::SumOfNorms),
            Err(BatchError::SumOfNorms)
        );
        assert_eq!(
            BatchIndex::new(&w[..2], 2, &[1.0], Distance::WeightedSumNorm),
            Err(BatchError::TooFew(1))
        );
        let index = BatchIndex::new(&w, 2, &[1.0], Distance::WeightedSumNorm).expect("index");
        assert!(matches!(
            index.prepare(&[1.0, 2.0, 3.0]),
            Err(BatchError::QueryLength { expected: 2, .. })
        ));
    }
}
