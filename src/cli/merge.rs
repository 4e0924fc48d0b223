//! `affcore merge`: the shards of a crowd into the results one run gives.

use std::path::PathBuf;

use affcore::experiments::crowd::{
    check_merge_out, crowd_results, read_shards, report_section, write_outputs,
};
use anyhow::{Context, Result};
use clap::Args;

/// `affcore merge`'s arguments.
#[derive(Args)]
pub struct MergeArgs {
    /// Output folder for results.json, sessions.csv and report.md.
    #[arg(long)]
    pub out: PathBuf,
    /// Shard folders (or their crowd-shard.json files), all N of them.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
}

/// Reads every shard (all N of them), checks that they belong together and
/// that their records are what the scenario and seed imply, and writes the
/// crowd's `results.json`, `sessions.csv` and `report.md` into `--out`,
/// which must lie outside every shard's folder.
pub fn command(args: MergeArgs) -> Result<()> {
    let MergeArgs { out, shards } = args;
    check_merge_out(&out, &shards)?;
    let (crowd, scenario, seed, records) = read_shards(&shards)?;
    let results = crowd_results(&crowd, &scenario, seed, &records);
    // As a run's, the files go into place together once all are written.
    let staging = affcore::io::output::Staging::begin(&out)?;
    let staged = staging.dir().to_owned();
    write_outputs(&staged, &results, &records)?;
    let report = format!(
        "# {scenario}: merged from {} shards\n{}",
        shards.len(),
        report_section(&results)
    );
    let path = staged.join("report.md");
    affcore::io::output::write_atomic(&path, report.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    staging.commit()?;
    out!(
        "merged {} sessions from {} shards into {}",
        records.len(),
        shards.len(),
        out.display()
    );
    Ok(())
}
