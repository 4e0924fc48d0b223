//! The heads of a network's searched rows, transposed for the pruned search.
//!
//! The pruned search (`wide.rs`, `pruned.rs`) first bounds every neuron's
//! key from the first [`HEAD`] values of its row. Read from the rows, that
//! costs a horizontal sum per neuron and a strided read. [`Heads`] keeps those
//! values a second time as `f32`, transposed by blocks of 16 neurons: in
//! block `b`, value `k` of the block's neurons lies side by side at
//! `(b * HEAD + k) * 16`. The bounds of a block are then vertical
//! arithmetic, one lane a neuron. For an `f32` network they are the
//! row-wise bounds bit for bit (the values are the rows' own, summed in the
//! same order); for an `f64` network they are `f32` arithmetic on the
//! rounded values with a margin that covers every rounding (see
//! `block_bounds_f64`), which needs each row's largest head magnitude, kept
//! beside. A block's lanes past the last neuron hold zeros.
//!
//! The heads are a function of the rows, like the collapsed rows: the
//! network rewrites a neuron's head whenever its searched row changes, and
//! files and equality leave them out.

use crate::real::Real;

/// Values of a row that bound its key.
pub(crate) const HEAD: usize = 32;

/// A network at least this large keeps heads: a smaller one is searched in
/// one pass.
pub(crate) const HEADS_MIN: usize = 32;

/// A network's searched rows need this many values for heads: the rows'
/// first block of 32 must leave at least as many again to skip.
pub(crate) const HEADS_MIN_DIM: usize = 64;

/// The transposed first [`HEAD`] values of every searched row, as `f32`
/// (rounded to nearest from `f64` rows), with each row's largest such
/// magnitude (empty where the network does not keep them).
#[derive(Clone, Debug, Default)]
pub(crate) struct Heads {
    values: Vec<f32>,
    magnitudes: Vec<f32>,
    len: usize,
}

impl Heads {
    /// Bytes of heap the heads hold.
    pub(crate) fn heap_bytes(&self) -> usize {
        (self.values.capacity() + self.magnitudes.capacity()) * std::mem::size_of::<f32>()
    }

    /// Neurons a block: one 64-byte vector of `f32`.
    pub(crate) const LANES: usize = 16;

    /// Heads of `rows` (`dim` values a row).
    pub(crate) fn of<F: Real>(rows: &[F], dim: usize) -> Heads {
        let mut heads = Heads::default();
        for (i, row) in rows.chunks_exact(dim).enumerate() {
            heads.set(i, row);
        }
        heads
    }

    /// Whether no heads are kept.
    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The transposed values, `ceil(len / LANES) * HEAD * LANES` of them.
    pub(crate) fn values(&self) -> &[f32] {
        &self.values
    }

    /// Each neuron's largest head magnitude, `max_k |value k|` (zero in a
    /// block's lanes past the last neuron), `ceil(len / LANES) * LANES`
    /// of them.
    pub(crate) fn magnitudes(&self) -> &[f32] {
        &self.magnitudes
    }

    /// Writes neuron `i`'s head (the first [`HEAD`] values of `row`):
    /// rewrites it, or appends it where `i` is the next neuron.
    pub(crate) fn set<F: Real>(&mut self, i: usize, row: &[F]) {
        debug_assert!(i <= self.len && row.len() >= HEAD);
        if i == self.len {
            if self.len.is_multiple_of(Self::LANES) {
                self.values
                    .resize(self.values.len() + HEAD * Self::LANES, 0.0);
                self.magnitudes
                    .resize(self.magnitudes.len() + Self::LANES, 0.0);
            }
            self.len += 1;
        }
        let (block, lane) = (i / Self::LANES, i % Self::LANES);
        let at = block * HEAD * Self::LANES + lane;
        let mut magnitude = 0.0f32;
        for (k, &v) in row[..HEAD].iter().enumerate() {
            // Exact for f32 rows; to nearest (infinite past f32's range)
            // for f64 rows.
            let v = v.to_f64() as f32;
            self.values[at + k * Self::LANES] = v;
            magnitude = magnitude.max(v.abs());
        }
        self.magnitudes[i] = magnitude;
    }
}
