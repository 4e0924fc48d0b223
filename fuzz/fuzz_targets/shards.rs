//! Shard merging: any bytes are read as a crowd shard and merged (as the
//! only shard) or refused; a merged crowd's results are computed.
#![no_main]

use std::path::PathBuf;

use affcore::experiments::crowd::{ShardFile, crowd_results, merge_shards};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = serde_json::from_slice::<ShardFile>(data) else {
        return;
    };
    if let Ok((crowd, scenario, seed, records)) =
        merge_shards(vec![(PathBuf::from("fuzz/crowd-shard.json"), file)])
    {
        let _ = crowd_results(&crowd, &scenario, seed, &records);
    }
});
