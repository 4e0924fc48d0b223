//! A shard's records on disk, and merging all N shards back into the
//! records one run would have made.
//!
//! Merging trusts nothing it can check. Every shard must hold the same
//! scenario (its whole text, compared as parsed TOML, so comments and
//! layout may differ), seed, shard count, engine version and policy (the
//! SHA-256 digest of the policy file's bytes); each shard exactly the
//! sessions `i % N == I`; and each record what the scenario and seed imply:
//! the session's core condition, its participant's acceptance model and
//! style, the robot's first offer, offers in [0, 100] points, a mood in
//! [-1, 1]^2, and the participant's answers replayed from its own seed
//! against the recorded offers (every offer but the last rejected, the last
//! accepted or the twentieth rejection, the outcome and rejections as
//! recorded). Only the robot's later offers and mood, which need the trained
//! networks, are taken as recorded.

use crate::error::PathError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use affcore_components::negotiation::{MAX_REJECTIONS, Outcome};
use affcore_components::synth::derive_seed;
use serde::{Deserialize, Serialize};

use crate::io::output::write_atomic;

use super::{CrowdRecord, CrowdSpec, Shard, drawn_participant};

/// Why shards cannot be read or merged. Each message names the shard's
/// file and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ShardError {
    /// A file or folder cannot be read, created or written.
    #[error(transparent)]
    Io(#[from] PathError),
    /// The file is not a shard file's JSON.
    #[error("{}: not a crowd shard file", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// The merge's output folder is a shard's folder or lies inside one
    /// (or is the folder of a shard given as its file): the shard's files
    /// would be replaced by the merged crowd's.
    #[error(
        "--out {}: is the folder of shard {} or inside it; merging there would remove the \
         shard's files (choose an output folder outside every shard's)",
        out.display(),
        shard.display()
    )]
    OutIsInput {
        /// The output folder.
        out: PathBuf,
        /// The shard it is or lies in.
        shard: PathBuf,
    },
    /// The shards do not make one crowd: a field out of range, a shard
    /// of another run, a missing or doubled shard, a record that its
    /// session cannot have.
    #[error("{message}")]
    Invalid {
        /// The file, the field and the value.
        message: String,
    },
}

/// Returns a [`ShardError::Invalid`] from the function.
macro_rules! refused {
    ($($message:tt)+) => {
        return Err(ShardError::Invalid { message: format!($($message)+) })
    };
}

fn invalid(context: String, error: &(dyn std::error::Error + 'static)) -> ShardError {
    ShardError::Invalid {
        message: format!("{context}: {}", crate::error::chain_text(error)),
    }
}

type Result<T, E = ShardError> = std::result::Result<T, E>;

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
    /// The engine's version that ran the shard.
    pub version: String,
    /// The scenario file's text.
    pub scenario_text: String,
    /// The SHA-256 digest of the policy file the crowd played, in hex.
    pub policy_digest: String,
    /// The shard's records, in index order.
    pub records: Vec<CrowdRecord>,
}

/// The shard file's format tag.
pub const SHARD_FORMAT: &str = "affcore-crowd-shard";

/// Refuses a merge's output folder `out` that is a shard's folder or lies
/// inside one, or the folder of a shard given as its file (the merge would
/// replace the shard's files); symbolic links and `..` are resolved before
/// the paths are compared.
pub fn check_merge_out(out: &Path, shards: &[PathBuf]) -> Result<()> {
    let real_out = real_path(out);
    for shard in shards {
        let refused = if shard.is_dir() {
            real_out.starts_with(real_path(shard))
        } else {
            let folder = shard.parent().filter(|p| !p.as_os_str().is_empty());
            real_out == real_path(folder.unwrap_or(Path::new(".")))
        };
        if refused {
            return Err(ShardError::OutIsInput {
                out: out.to_owned(),
                shard: shard.clone(),
            });
        }
    }
    Ok(())
}

/// `path` made absolute, with its longest existing ancestor's symbolic
/// links and `..` resolved (the rest does not exist yet).
fn real_path(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let mut existing = absolute.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(real) = existing.canonicalize() {
            return rest.iter().rev().fold(real, |p, c| p.join(c));
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_owned());
                existing = parent;
            }
            _ => return absolute,
        }
    }
}

/// Writes a shard's file into `out`.
pub(crate) fn write_shard(out: &Path, file: &ShardFile) -> Result<PathBuf> {
    std::fs::create_dir_all(out).map_err(PathError::at(out, "cannot create the output folder"))?;
    let path = out.join("crowd-shard.json");
    write_shard_file(&path, file)?;
    Ok(path)
}

/// The file a stopped crowd keeps its finished sessions in (in the crowd's
/// output folder, beside its staged outputs), for `--resume`.
pub const PROGRESS_FILE: &str = "crowd-progress.json";
/// The progress file's format tag (a shard file's fields, with the
/// finished sessions' records only).
pub const PROGRESS_FORMAT: &str = "affcore-crowd-progress";

/// Writes a shard file (or a stopped crowd's progress) to `path`, complete
/// or not at all.
pub(crate) fn write_shard_file(path: &Path, file: &ShardFile) -> Result<()> {
    let bytes = serde_json::to_vec(file).map_err(|source| ShardError::Format {
        path: path.to_owned(),
        source,
    })?;
    write_atomic(path, &bytes).map_err(PathError::at(path, "cannot write"))?;
    Ok(())
}

/// Reads a stopped run's progress at `path` and checks it as `affcore
/// merge` checks a shard: it must be of the run that `this` describes (the
/// same scenario, seed, shard, engine version and policy; `this` holds no
/// records), and each record what its session implies, in index order.
/// Returns its records.
pub(crate) fn read_progress(path: &Path, this: &ShardFile) -> Result<Vec<CrowdRecord>> {
    let text = crate::resources::read_whole_string(path)
        .map_err(PathError::at(path, "cannot read the crowd's progress"))?;
    let file: ShardFile = serde_json::from_str(&text).map_err(|source| ShardError::Format {
        path: path.to_owned(),
        source,
    })?;
    if file.format != PROGRESS_FORMAT {
        refused!(
            "{}: field `format` = {:?}: expected {PROGRESS_FORMAT:?}",
            path.display(),
            file.format
        );
    }
    let table = scenario_table(path, &file)?;
    let this_table: toml::Table = toml::from_str(&this.scenario_text).map_err(|e| {
        invalid(
            format!("{}: this run's scenario", this.scenario),
            &e as &(dyn std::error::Error + 'static),
        )
    })?;
    check_same(
        path,
        &file,
        &table,
        Path::new("this run"),
        this,
        &this_table,
    )?;
    if file.shard != this.shard {
        refused!(
            "{}: field `shard` = {}/{}: this run plays shard {}/{}",
            path.display(),
            file.shard.part,
            file.shard.count,
            this.shard.part,
            this.shard.count
        );
    }
    let crowd_seed = derive_seed(file.seed, "crowd");
    let mut last = None;
    for (k, r) in file.records.iter().enumerate() {
        let i = r.index;
        if i >= file.crowd.sessions || !file.shard.holds(i) || last.is_some_and(|l| i <= l) {
            refused!(
                "{}: field `records[{k}].index` = {i}: not the next session of shard {}/{} of \
                 the crowd's {}",
                path.display(),
                file.shard.part,
                file.shard.count,
                file.crowd.sessions
            );
        }
        check_record(&file.crowd, crowd_seed, r).map_err(|e| ShardError::Invalid {
            message: format!("{}: session {i} (`records[{k}]`): {e}", path.display()),
        })?;
        last = Some(i);
    }
    Ok(file.records)
}

/// The SHA-256 digest of `bytes`, in hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Reads shard files (each a `crowd-shard.json` or a folder holding one),
/// checks that they are the complete set of one crowd's shards and that
/// every record is what the scenario and seed imply (see the module's
/// documentation), and returns the crowd section, scenario, seed and all
/// records in index order.
pub fn read_shards(paths: &[PathBuf]) -> Result<(CrowdSpec, String, u64, Vec<CrowdRecord>)> {
    let mut files: Vec<(PathBuf, ShardFile)> = Vec::new();
    for p in paths {
        let path = if p.is_dir() {
            p.join("crowd-shard.json")
        } else {
            p.clone()
        };
        let text = crate::resources::read_whole_string(&path)
            .map_err(PathError::at(&path, "cannot read the shard"))?;
        let file: ShardFile = serde_json::from_str(&text).map_err(|source| ShardError::Format {
            path: path.clone(),
            source,
        })?;
        files.push((path, file));
    }
    merge_shards(files)
}

/// [`read_shards`] on shard files already read: `(path, file)` pairs.
pub fn merge_shards(
    files: Vec<(PathBuf, ShardFile)>,
) -> Result<(CrowdSpec, String, u64, Vec<CrowdRecord>)> {
    for (path, file) in &files {
        if file.format != SHARD_FORMAT {
            refused!(
                "{}: field `format` = {:?}: expected {SHARD_FORMAT:?}",
                path.display(),
                file.format
            );
        }
        let Shard { part, count } = file.shard;
        if count == 0 || part >= count {
            refused!(
                "{}: field `shard` = {part}/{count}: need 0 <= part < count",
                path.display()
            );
        }
    }
    let Some((first_path, first)) = files.first() else {
        refused!("no shards to merge");
    };
    let (crowd, scenario, seed) = (first.crowd.clone(), first.scenario.clone(), first.seed);
    let tables: Vec<toml::Table> = files
        .iter()
        .map(|(path, f)| scenario_table(path, f))
        .collect::<Result<_>>()?;
    for ((path, f), table) in files.iter().zip(&tables) {
        check_same(path, f, table, first_path, first, &tables[0])?;
    }
    let count = first.shard.count;
    let mut have: BTreeMap<usize, &Path> = BTreeMap::new();
    for (path, f) in &files {
        if let Some(other) = have.insert(f.shard.part, path) {
            refused!(
                "{} and {}: both are shard {}/{count}",
                other.display(),
                path.display(),
                f.shard.part
            );
        }
    }
    // Parts are distinct and below count: one is missing unless there are
    // count of them.
    if let Some(missing) = (0..count).find(|p| !have.contains_key(p)) {
        refused!("shard {missing}/{count} is missing");
    }
    let crowd_seed = derive_seed(seed, "crowd");
    for (path, f) in &files {
        check_records(path, f, crowd_seed)?;
    }
    let mut records: Vec<CrowdRecord> = files.into_iter().flat_map(|(_, f)| f.records).collect();
    records.sort_by_key(|r| r.index);
    if records.len() != crowd.sessions || records.iter().enumerate().any(|(i, r)| r.index != i) {
        refused!(
            "the shards hold {} sessions, not the crowd's {} exactly once each",
            records.len(),
            crowd.sessions
        );
    }
    Ok((crowd, scenario, seed, records))
}

/// The shard's scenario text as parsed TOML, its `[crowd]` checked against
/// the shard's `crowd`.
fn scenario_table(path: &Path, f: &ShardFile) -> Result<toml::Table> {
    f.crowd
        .validate()
        .map_err(|e| invalid(format!("{}: field `crowd`", path.display()), &e))?;
    let not_a_scenario = || {
        format!(
            "{}: field `scenario_text`: not a scenario file",
            path.display()
        )
    };
    let table: toml::Table =
        toml::from_str(&f.scenario_text).map_err(|e| invalid(not_a_scenario(), &e))?;
    let parsed = crate::engine::scenario::LoadedScenario::from_table(
        table.clone(),
        path,
        Path::new("."),
        &f.scenario_text,
        &crate::experiments::registry(),
    )
    .map_err(|e| ShardError::Invalid {
        message: format!("{}: {e:#}", not_a_scenario()),
    })?;
    let same_crowd = match parsed.spec::<super::Crowd>() {
        Some(c) => {
            let json = |c: &CrowdSpec| {
                serde_json::to_value(c).map_err(|source| ShardError::Format {
                    path: path.to_owned(),
                    source,
                })
            };
            json(c)? == json(&f.crowd)?
        }
        None => false,
    };
    if !same_crowd {
        refused!(
            "{}: field `crowd` is not the `[crowd]` of the shard's own scenario",
            path.display()
        );
    }
    Ok(table)
}

/// An error unless shard `f` belongs to the same crowd as `first`.
fn check_same(
    path: &Path,
    f: &ShardFile,
    table: &toml::Table,
    first_path: &Path,
    first: &ShardFile,
    first_scenario: &toml::Table,
) -> Result<()> {
    let against = || {
        format!(
            "{}: not a shard of the same crowd as {}",
            path.display(),
            first_path.display()
        )
    };
    let fields: [(&str, String, String); 5] = [
        ("scenario", f.scenario.clone(), first.scenario.clone()),
        ("seed", f.seed.to_string(), first.seed.to_string()),
        (
            "shard.count",
            f.shard.count.to_string(),
            first.shard.count.to_string(),
        ),
        ("version", f.version.clone(), first.version.clone()),
        (
            "policy_digest",
            f.policy_digest.clone(),
            first.policy_digest.clone(),
        ),
    ];
    for (field, a, b) in fields {
        if a != b {
            refused!("{}: field `{field}` = {a:?}, against {b:?}", against());
        }
    }
    if table != first_scenario {
        let mut keys: Vec<&String> = table.keys().chain(first_scenario.keys()).collect();
        keys.sort();
        keys.dedup();
        let differ: Vec<String> = keys
            .into_iter()
            .filter(|k| table.get(*k) != first_scenario.get(*k))
            .map(|k| format!("`{k}`"))
            .collect();
        refused!(
            "{}: field `scenario_text`: the scenarios differ in {}",
            against(),
            differ.join(", ")
        );
    }
    Ok(())
}

/// An error unless shard `f` holds exactly its sessions, each what the
/// scenario and the crowd's seed imply.
fn check_records(path: &Path, f: &ShardFile, crowd_seed: u64) -> Result<()> {
    let spec = &f.crowd;
    let expected = (0..spec.sessions).filter(|&i| f.shard.holds(i));
    let mut n = 0;
    for (k, (record, i)) in f.records.iter().zip(expected.clone()).enumerate() {
        if record.index != i {
            refused!(
                "{}: field `records[{k}].index` = {}: shard {}/{} holds session {i} there",
                path.display(),
                record.index,
                f.shard.part,
                f.shard.count
            );
        }
        check_record(spec, crowd_seed, record).map_err(|e| ShardError::Invalid {
            message: format!("{}: session {i} (`records[{k}]`): {e}", path.display()),
        })?;
        n += 1;
    }
    let want = expected.count();
    if n != want || f.records.len() != want {
        refused!(
            "{}: field `records`: {} records, where shard {}/{} holds {want} of the crowd's {} \
             sessions",
            path.display(),
            f.records.len(),
            f.shard.part,
            f.shard.count,
            spec.sessions
        );
    }
    Ok(())
}

/// The share whose points the record shows (the record keeps 100 times the
/// share; the nearest share that gives exactly those points).
fn share_of(points: f64) -> f64 {
    let s = points / 100.0;
    [s, s.next_up(), s.next_down()]
        .into_iter()
        .find(|c| 100.0 * c == points)
        .unwrap_or(s)
}

/// An error naming the field unless `r` is what session `r.index` of the
/// crowd implies.
fn check_record(spec: &CrowdSpec, crowd_seed: u64, r: &CrowdRecord) -> Result<()> {
    let i = r.index;
    let condition = &spec.conditions[i % spec.conditions.len()];
    if &r.condition != condition {
        refused!(
            "field `condition` = {:?}: the crowd gives it {condition:?}",
            r.condition
        );
    }
    let (mut participant, first) = drawn_participant(spec, crowd_seed, i);
    if r.acceptance != participant.model.name() {
        refused!(
            "field `acceptance` = {:?}: its participant is drawn {:?}",
            r.acceptance,
            participant.model.name()
        );
    }
    if r.style != participant.style {
        refused!(
            "field `style` = {:?}: its participant is drawn {:?}",
            r.style,
            participant.style
        );
    }
    if let Some(k) = r.offers.iter().position(|p| !(0.0..=100.0).contains(p)) {
        refused!(
            "field `offers[{k}]` = {}: points lie in [0, 100]",
            r.offers[k]
        );
    }
    if let Some(m) = r.mood
        && m.iter().any(|v| !(-1.0..=1.0).contains(v))
    {
        refused!("field `mood` = {m:?}: arousal and valence lie in [-1, 1]");
    }
    if r.fault.is_some() {
        // A skipped session stopped anywhere; only its start is known.
        if r.outcome.is_some() {
            refused!(
                "field `outcome` = {:?}: a skipped session has none",
                r.outcome
            );
        }
    }
    if let Some(&points) = r.offers.first()
        && points != 100.0 * first.participant
    {
        refused!(
            "field `offers[0]` = {points}: the robot's first offer is {}",
            100.0 * first.participant
        );
    }
    // The participant's answers, replayed from its own seed.
    participant.introduce(spec.introduction);
    let mut rejections = 0;
    let mut ended = None;
    for (k, &points) in r.offers.iter().enumerate() {
        if ended.is_some() {
            refused!(
                "field `offers[{k}]` = {points}: the negotiation ended ({:?}) at offer {}",
                ended,
                k - 1
            );
        }
        let s = share_of(points);
        if participant.answer(s) {
            ended = Some(Outcome::Accepted);
        } else {
            rejections += 1;
            if rejections >= MAX_REJECTIONS {
                ended = Some(Outcome::Aborted);
            } else {
                participant.react(s, spec.watch);
            }
        }
    }
    // A skipped session stopped anywhere: its outcome and rejections are
    // not the replay's to judge.
    if r.fault.is_none() {
        if r.outcome != ended {
            refused!(
                "field `outcome` = {:?}: the participant's answers to its offers give {ended:?}",
                r.outcome
            );
        }
        if r.rejections != rejections {
            refused!(
                "field `rejections` = {}: the participant rejects {rejections} of its offers",
                r.rejections
            );
        }
    }
    Ok(())
}
