//! The batched BMU search's CPU back-end: a batch of queries split across
//! the rayon pool, each part searched by the one-thread kernel of
//! [`affcore_components::gwr::batch`]. Every query's result depends on that
//! query alone, so the results are the same for any thread count.

use affcore_components::gwr::Winners;
use affcore_components::gwr::batch::{BatchError, BatchIndex};
use rayon::prelude::*;

/// Queries per parallel task: enough to keep a tile of neurons busy in the
/// cache, few enough to balance two cores on small batches.
const TASK_QUERIES: usize = 96;

/// The winners of each prepared query, searched on the current rayon pool.
pub fn search_parallel(
    index: &BatchIndex,
    queries: &[f32],
) -> Result<Vec<Winners<f32>>, BatchError> {
    let p = index.query_len();
    if !queries.len().is_multiple_of(p) {
        return Err(BatchError::QueryLength {
            expected: p,
            got: queries.len() % p,
        });
    }
    let parts: Vec<Result<Vec<Winners<f32>>, BatchError>> = queries
        .par_chunks(TASK_QUERIES * p)
        .map(|part| index.search(part))
        .collect();
    let mut out = Vec::with_capacity(queries.len() / p);
    for part in parts {
        out.extend(part?);
    }
    Ok(out)
}
