//! Thousands of concurrent sessions: simulated participants (each with its
//! own perception source, answers and affective memory) negotiating with
//! robots of several core conditions, all in one World. A crowd's sessions
//! are the study's: users, robots, sessions and offers as entities, every
//! chunk one run of the session schedule ([`crate::engine::world::run_chunk`]),
//! whose phases run over the sessions in parallel.
//!
//! Session `i` of the crowd draws everything from the run's seed and `i`
//! alone (with `paired = true`, from its participant `i / C`: the same
//! person meets each of the C conditions, and effects are paired
//! differences), so a shard (`--shard I/N` runs the sessions with `i % N == I`)
//! produces exactly the records the whole run would, and `affcore merge`
//! turns the shards' records into the same results as one run.

mod analysis;
mod chain;
mod experiment;
pub mod findings;
mod report;
mod run;
mod shards;
mod spec;

pub use crate::engine::shard::Shard;
pub use analysis::{
    ConditionPair, CrowdCondition, CrowdResults, PairedEffect, SkippedSession, crowd_results,
    paired_effects,
};
pub use chain::{ChainLink, chain_links};
pub use experiment::{Crowd, CrowdRun, CrowdSummary};
pub use report::{paired_text, report_section, write_outputs};
pub use run::*;
pub use shards::{
    PROGRESS_FILE, PROGRESS_FORMAT, SHARD_FORMAT, ShardError, ShardFile, check_merge_out,
    merge_shards, read_shards,
};
pub(crate) use shards::{read_progress, write_shard, write_shard_file};
pub use spec::*;
