//! A shard's records on disk, and merging all N shards back into the
//! records one run would have made.

use super::*;

/// What a shard writes (`crowd-shard.json`): its records and what must
/// match across the shards of one crowd.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardFile {
    /// `affcore-crowd-shard`.
    pub format: String,
    /// The scenario.
    pub scenario: String,
    /// The run's seed.
    pub seed: u64,
    /// Which shard.
    pub shard: Shard,
    /// The crowd section the shard ran (all shards must agree).
    pub crowd: CrowdSpec,
    /// The shard's records, in index order.
    pub records: Vec<CrowdRecord>,
}

/// The shard file's format tag.
pub const SHARD_FORMAT: &str = "affcore-crowd-shard";

/// Writes a shard's file into `out`.
pub fn write_shard(out: &Path, file: &ShardFile) -> Result<PathBuf> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let path = out.join("crowd-shard.json");
    write_atomic(&path, &serde_json::to_vec(file)?)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(path)
}

/// Reads shard files (each a `crowd-shard.json` or a folder holding one),
/// checks that they are the complete set of one crowd's shards, and returns
/// the crowd section, scenario, seed and all records in index order.
pub fn read_shards(paths: &[PathBuf]) -> Result<(CrowdSpec, String, u64, Vec<CrowdRecord>)> {
    let mut files: Vec<(PathBuf, ShardFile)> = Vec::new();
    for p in paths {
        let path = if p.is_dir() {
            p.join("crowd-shard.json")
        } else {
            p.clone()
        };
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: cannot read the shard", path.display()))?;
        let file: ShardFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a crowd shard file", path.display()))?;
        if file.format != SHARD_FORMAT {
            bail!(
                "{}: field `format` = {:?}: expected {SHARD_FORMAT:?}",
                path.display(),
                file.format
            );
        }
        files.push((path, file));
    }
    let Some((first_path, first)) = files.first() else {
        bail!("no shards to merge");
    };
    let (crowd, scenario, seed) = (first.crowd.clone(), first.scenario.clone(), first.seed);
    let crowd_json = serde_json::to_string(&first.crowd)?;
    for (path, f) in &files[1..] {
        let same = f.scenario == first.scenario
            && f.seed == first.seed
            && f.shard.count == first.shard.count
            && serde_json::to_string(&f.crowd)? == crowd_json;
        if !same {
            bail!(
                "{}: not a shard of the same crowd as {} (scenario {:?} seed {} of {} shards, \
                 against {:?} seed {} of {})",
                path.display(),
                first_path.display(),
                f.scenario,
                f.seed,
                f.shard.count,
                first.scenario,
                first.seed,
                first.shard.count
            );
        }
    }
    let count = first.shard.count;
    let mut have = vec![None; count];
    for (path, f) in &files {
        if let Some(other) = have[f.shard.part].replace(path.clone()) {
            bail!(
                "{} and {}: both are shard {}/{count}",
                other.display(),
                path.display(),
                f.shard.part
            );
        }
    }
    if let Some(missing) = have.iter().position(Option::is_none) {
        bail!("shard {missing}/{count} is missing");
    }
    let mut records: Vec<CrowdRecord> = files.into_iter().flat_map(|(_, f)| f.records).collect();
    records.sort_by_key(|r| r.index);
    if records.len() != crowd.sessions || records.iter().enumerate().any(|(i, r)| r.index != i) {
        bail!(
            "the shards hold {} sessions, not the crowd's {} exactly once each",
            records.len(),
            crowd.sessions
        );
    }
    Ok((crowd, scenario, seed, records))
}
