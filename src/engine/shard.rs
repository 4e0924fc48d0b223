//! Which part of a crowd's sessions a run plays (`--shard I/N`), so that
//! shards of one crowd run on several machines and `affcore merge`
//! combines them.

use serde::{Deserialize, Serialize};

/// Which part of the sessions a run plays: those with `index % count ==
/// part`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, from 0.
    pub part: usize,
    /// Shards in all.
    pub count: usize,
}

impl Shard {
    /// The whole crowd.
    pub const WHOLE: Shard = Shard { part: 0, count: 1 };

    /// Parses `I/N` (0 <= I < N).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}`: expected I/N, e.g. 0/4"))?;
        let part: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: `{i}` is not a shard number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: `{n}` is not a shard count"))?;
        if count == 0 || part >= count {
            return Err(format!("`{text}`: need 0 <= I < N"));
        }
        Ok(Shard { part, count })
    }

    /// Whether session `index` belongs to this shard.
    pub fn holds(&self, index: usize) -> bool {
        index % self.count == self.part
    }
}
