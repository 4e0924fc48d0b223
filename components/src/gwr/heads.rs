//! The heads of a network's searched rows, transposed for the pruned search.
//!
//! The pruned search (see `wide.rs`) first bounds every neuron's key from
//! the first [`HEAD`] values of its row. Read from the rows, that costs a
//! horizontal sum per neuron and a strided read. [`Heads`] keeps those
//! values a second time, transposed by blocks of one vector's lanes (16
//! neurons in `f32`, 8 in `f64`): in block `b`, value `k` of the block's
//! neurons lies side by side at `(b * HEAD + k) * lanes`. The bounds of a
//! block are then vertical arithmetic, one lane a neuron, summed in the
//! same order as the row-wise bound, so they are the same bounds bit for
//! bit. A block's lanes past the last neuron hold zeros.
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

/// The transposed first [`HEAD`] values of every searched row (empty where
/// the network does not keep them).
#[derive(Clone, Debug, Default)]
pub(crate) struct Heads<F> {
    values: Vec<F>,
    len: usize,
}

impl<F: Real> Heads<F> {
    /// Neurons a block: one 64-byte vector of `F`.
    pub(crate) const LANES: usize = 64 / std::mem::size_of::<F>();

    /// Heads of `rows` (`dim` values a row), or none where `keep` is false.
    pub(crate) fn of(rows: &[F], dim: usize, keep: bool) -> Heads<F> {
        let mut heads = Heads::default();
        if keep {
            for row in rows.chunks_exact(dim) {
                heads.push(row);
            }
        }
        heads
    }

    /// Whether no heads are kept.
    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The transposed values, `ceil(len / LANES) * HEAD * LANES` of them.
    pub(crate) fn values(&self) -> &[F] {
        &self.values
    }

    /// Appends a neuron's head (the first [`HEAD`] values of `row`).
    pub(crate) fn push(&mut self, row: &[F]) {
        if self.len.is_multiple_of(Self::LANES) {
            self.values
                .resize(self.values.len() + HEAD * Self::LANES, F::ZERO);
        }
        self.len += 1;
        self.set(self.len - 1, row);
    }

    /// Rewrites neuron `i`'s head from `row`.
    pub(crate) fn set(&mut self, i: usize, row: &[F]) {
        debug_assert!(i < self.len && row.len() >= HEAD);
        let (block, lane) = (i / Self::LANES, i % Self::LANES);
        let at = block * HEAD * Self::LANES + lane;
        for (k, &v) in row[..HEAD].iter().enumerate() {
            self.values[at + k * Self::LANES] = v;
        }
    }
}
