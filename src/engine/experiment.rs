//! What an experiment is to the engine, and the registry of those a run
//! knows.
//!
//! An experiment owns one section of a scenario file (`[study]`,
//! `[mood-experiment]`, ...): it parses that section into its own spec,
//! checks it, runs on the trained networks, and says what `summary.json`,
//! `report.md` and the sensitivity table keep of it. The engine knows
//! experiments only through this trait and a [`Registry`] of them, in the
//! shape of bevy's plugins: the built-in ones are
//! [`crate::experiments::registry`], and another crate adds its own with
//! [`Registry::with`].
//!
//! ```
//! use affcore::engine::experiment::{Context, Experiment, ExperimentError, Plan};
//! use affcore::engine::scenario::parse_scenario;
//!
//! /// Counts to the number its section names.
//! struct Count;
//!
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct CountSpec {
//!     to: u32,
//! }
//!
//! impl Experiment for Count {
//!     const SECTION: &'static str = "count";
//!     const FOLDER: &'static str = "count";
//!     type Spec = CountSpec;
//!     type Output = u32;
//!     type Summary = u32;
//!     type Findings = ();
//!
//!     fn check(spec: &CountSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
//!         if spec.to == 0 {
//!             let source = plan.source.display();
//!             return Err(format!("{source}: field `count.to` = 0: must be at least 1").into());
//!         }
//!         Ok(())
//!     }
//!     fn run(spec: &CountSpec, _cx: &Context<'_>) -> Result<u32, ExperimentError> {
//!         Ok((1..=spec.to).sum())
//!     }
//!     fn summary(output: &u32) -> u32 {
//!         *output
//!     }
//!     fn report(output: &u32) -> String {
//!         format!("\n## Count\n\nThe sum is {output}.\n")
//!     }
//! }
//!
//! let registry = affcore::experiments::registry().with::<Count>();
//! let text = "name = \"counting\"\n[count]\nto = 4\n";
//! let loaded = parse_scenario(text, "c.toml".as_ref(), ".".as_ref(), &registry).unwrap();
//! assert_eq!(loaded.spec::<Count>().map(|s| s.to), Some(4));
//! // Without the registration the section is unknown.
//! let err = affcore::experiments::parse_scenario(text, "c.toml".as_ref(), ".".as_ref());
//! assert!(format!("{:#}", err.unwrap_err()).contains("unknown field `count`"));
//! ```

use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Result;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::engine::networks::Networks;
use crate::engine::runner::RunOptions;
use crate::engine::scenario::{LoadedScenario, PlannedNetwork, Scenario};
use crate::engine::shard::Shard;
pub use crate::error::ExperimentError;

/// When an experiment runs: before the networks are trained (its output is
/// their data) or on the trained networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Before training: the media perception, whose features networks train on.
    BeforeNetworks,
    /// On the trained networks.
    OnNetworks,
}

/// Whether an experiment runs the scenario's robot, the Perception-GWR and
/// the four cores its `[robot]` section names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotUse {
    /// It does not.
    None,
    /// It does, with simulated participants rendered through the synthetic
    /// feature space: the Perception-GWR must be trained on `features`.
    Features,
    /// It does, on clips: a Perception-GWR trained on `features` or `media`.
    FeaturesOrMedia,
}

/// One experiment of a scenario: its section, how it is checked, what it
/// reads, what it makes, and how it is reported.
///
/// The runner, `affcore check` and the report go through the scenario's
/// [`Registry`]. An experiment writes its own files (into
/// [`Context::folder`]) while it runs; `summary.json` keeps its
/// [`Experiment::Summary`] under the key of its section.
pub trait Experiment: 'static {
    /// Its section in a scenario file (`study`, `mood-experiment`, ...),
    /// and its key in `summary.json` and `sensitivity.json`.
    const SECTION: &'static str;
    /// Its folder inside the output folder when a scenario runs several
    /// experiments.
    const FOLDER: &'static str;
    /// When it runs.
    const STAGE: Stage = Stage::OnNetworks;
    /// Whether a shard of a crowd (`--shard`) plays it: only what the
    /// crowd needs does.
    const IN_SHARD: bool = false;
    /// Whether it serves real participants when the run is a serve
    /// (`affcore study serve`): a serve runs it and what it reads, nothing
    /// else.
    const SERVES: bool = false;
    /// Whether it runs the scenario's robot (its `[robot]` networks), and
    /// on which Perception-GWRs.
    const ROBOT: RobotUse = RobotUse::None;
    /// Whether a `[[variant]]` may change its section (it has findings
    /// for the sensitivity table).
    const VARIES: bool = false;
    /// The sections of the experiments before it whose outputs it reads: a
    /// variant that changes one of them runs it again too.
    const READS: &'static [&'static str] = &[];
    /// Its section's type, parsed from the section's TOML.
    type Spec: DeserializeOwned + Send + Sync + 'static;
    /// What a run of it leaves in memory: its results and whatever the
    /// report and later experiments read.
    type Output;
    /// What `summary.json` keeps of it.
    type Summary: Serialize + DeserializeOwned + Clone + Debug + Send + Sync + 'static;
    /// What the sensitivity table reads of it (`()` for none).
    type Findings: Findings;

    /// The networks its section names, each with the field that names it
    /// (the robot's are checked by [`RobotUse`]).
    fn networks(_spec: &Self::Spec) -> Vec<(&'static str, &str)> {
        Vec::new()
    }
    /// The folder its section names for its files (its `folder` field),
    /// instead of [`Experiment::FOLDER`].
    fn named_folder(_spec: &Self::Spec) -> Option<&str> {
        None
    }
    /// Checks its section without running anything: ranges, the networks'
    /// roles, the files it names. Errors name the field and the value.
    fn check(spec: &Self::Spec, plan: &Plan<'_>) -> Result<(), ExperimentError>;
    /// Runs it and writes its files.
    fn run(spec: &Self::Spec, cx: &Context<'_>) -> Result<Self::Output, ExperimentError>;
    /// What `summary.json` keeps of a run.
    fn summary(output: &Self::Output) -> Self::Summary;
    /// Its section of the report.
    fn report(output: &Self::Output) -> String;
    /// Its findings, for the sensitivity table.
    fn findings(_output: &Self::Output) -> Option<Self::Findings> {
        None
    }
    /// What it leaves for the experiments after it.
    fn provide(_output: Self::Output, _provided: &mut Provided) {}
    /// Its finding in one line, beside the paper's where the paper has
    /// one: what `affcore run` prints when it ends (none: nothing).
    fn headline(_summary: &Self::Summary) -> Option<String> {
        None
    }
}

/// What the sensitivity table shows of one experiment under each reading:
/// columns of the table of all readings, tables of its own, and columns of
/// `sensitivity.png`.
pub trait Findings: Serialize + DeserializeOwned + Clone + Debug + Send + Sync + 'static {
    /// Its columns in the table of all readings.
    const COLUMNS: &'static [&'static str] = &[];
    /// Its cells in that table (one per column; `-` where a reading has no
    /// findings of it).
    fn cells(_findings: Option<&Self>) -> Vec<String> {
        Vec::new()
    }
    /// Its own tables, after the table of all readings: one row per reading
    /// that has its findings, named by the reading.
    fn tables(_rows: &[(&str, &Self)], _md: &mut String) {}
    /// Its columns in `sensitivity.png`.
    fn figure_columns() -> Vec<String> {
        Vec::new()
    }
    /// Its cells in `sensitivity.png` (one per figure column).
    fn figure_cells(&self) -> Vec<Cell> {
        Vec::new()
    }
}

/// An experiment without findings.
impl Findings for () {}

/// One cell of `sensitivity.png`: a share in [0, 1] (none: grey) and its
/// text.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// How often the paper's finding holds.
    pub share: Option<f64>,
    /// The cell's label.
    pub text: String,
}

impl Cell {
    /// A cell with nothing to show.
    pub fn none() -> Cell {
        Cell {
            share: None,
            text: "-".to_owned(),
        }
    }
}

/// What a scenario's check reads: the scenario and its planned networks.
pub struct Plan<'a> {
    /// The scenario file (for messages).
    pub source: &'a Path,
    /// The folder its relative paths start from.
    pub dir: &'a Path,
    /// The scenario's settings outside the experiments' sections.
    pub scenario: &'a Scenario,
    /// Its networks, validated and with their data, not trained.
    pub planned: &'a [PlannedNetwork],
    /// The part of the crowd the run plays (the whole crowd but for
    /// `--shard`).
    pub shard: Shard,
    pub(crate) loaded: &'a LoadedScenario,
}

impl Plan<'_> {
    /// The spec of experiment `E`, if the scenario has its section.
    pub fn spec<E: Experiment>(&self) -> Option<&E::Spec> {
        self.loaded.spec::<E>()
    }

    /// Checks that the scenario has a `[robot]` section, which the
    /// experiment of `section` runs on, and that its networks fit their
    /// roles (the Perception-GWR on `features`, or on `media` too where
    /// `media`; the cores on 2-d arousal-valence).
    pub(crate) fn check_robot(&self, section: &str, media: bool) -> Result<()> {
        let robot = self.loaded.robot(section)?;
        self.loaded.check_roles(self.planned, robot, media)
    }
}

/// What an experiment reads while it runs: the scenario's settings, the
/// trained networks, what the experiments before it left, and the run's
/// seed, output folder and flags.
pub struct Context<'a> {
    /// The scenario file (for messages).
    pub source: &'a Path,
    /// The folder its relative paths start from.
    pub dir: &'a Path,
    /// The scenario file's text (what recordings and shard records keep).
    pub text: &'a str,
    /// The scenario's settings outside the experiments' sections (for a
    /// variant, with its changes).
    pub scenario: &'a Scenario,
    /// The trained networks (none before training).
    pub networks: &'a Networks,
    /// The run's seed.
    pub seed: u64,
    /// The run's flags.
    pub options: &'a RunOptions,
    /// The live view, if the run serves one.
    pub live: Option<&'a Arc<crate::io::live::Live>>,
    /// The run's outputs on their way into place: paths the user named map
    /// into the stage the run writes into, and back for display.
    pub outputs: &'a crate::io::output::Staging,
    /// The folder this experiment writes into (inside the stage).
    pub folder: PathBuf,
    pub(crate) provided: &'a Provided,
    pub(crate) loaded: &'a LoadedScenario,
}

impl Context<'_> {
    /// What an experiment before this one left of type `T`.
    pub fn provided<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.provided.get::<T>()
    }

    /// The spec of experiment `E`, if the scenario has its section.
    pub fn spec<E: Experiment>(&self) -> Option<&E::Spec> {
        self.loaded.spec::<E>()
    }

    /// The `[robot]` section, which the experiment of `section` runs on.
    pub(crate) fn robot(&self, section: &str) -> Result<&crate::engine::scenario::Robot> {
        self.loaded.robot(section)
    }
}

/// What experiments leave for those after them, one value of each type
/// (the media perception's clips, the pre-trained policy's file).
#[derive(Clone, Default)]
pub struct Provided {
    values: HashMap<TypeId, Arc<dyn Any + Send + Sync>>,
}

impl Provided {
    /// Leaves `value` for the experiments after, replacing one of its type.
    pub fn insert<T: Any + Send + Sync>(&mut self, value: T) {
        self.values.insert(TypeId::of::<T>(), Arc::new(value));
    }

    /// The value of type `T`, if an experiment left one.
    pub fn get<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.values
            .get(&TypeId::of::<T>())
            .and_then(|v| v.downcast_ref::<T>())
    }
}

/// A value `summary.json` or `sensitivity.json` keeps: made by this run, or
/// read back from a file.
trait Kept: erased_serde::Serialize + Any + Debug + Send + Sync {
    fn as_any(&self) -> &dyn Any;
}

impl<T: Serialize + Any + Debug + Send + Sync> Kept for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
}

erased_serde::serialize_trait_object!(Kept);

#[derive(Clone, Debug)]
enum Entry {
    Made(Arc<dyn Kept>),
    Read(Json),
}

/// JSON read back from a file, its objects' keys in the file's order (so
/// that a summary read and written again is the same bytes).
#[derive(Clone, Debug)]
enum Json {
    Null,
    Bool(bool),
    Number(serde_json::Number),
    String(String),
    Array(Vec<Json>),
    Object(Vec<(String, Json)>),
}

impl Serialize for Json {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{SerializeMap, SerializeSeq};
        match self {
            Json::Null => serializer.serialize_unit(),
            Json::Bool(b) => serializer.serialize_bool(*b),
            Json::Number(n) => n.serialize(serializer),
            Json::String(s) => serializer.serialize_str(s),
            Json::Array(items) => {
                let mut seq = serializer.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            Json::Object(entries) => {
                let mut map = serializer.serialize_map(Some(entries.len()))?;
                for (key, value) in entries {
                    map.serialize_entry(key, value)?;
                }
                map.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Json;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("JSON")
            }
            fn visit_unit<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_none<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_some<D: serde::Deserializer<'de>>(self, d: D) -> Result<Json, D::Error> {
                Json::deserialize(d)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Json, E> {
                Ok(Json::Bool(b))
            }
            fn visit_i64<E>(self, n: i64) -> Result<Json, E> {
                Ok(Json::Number(n.into()))
            }
            fn visit_u64<E>(self, n: u64) -> Result<Json, E> {
                Ok(Json::Number(n.into()))
            }
            fn visit_f64<E>(self, n: f64) -> Result<Json, E> {
                Ok(serde_json::Number::from_f64(n).map_or(Json::Null, Json::Number))
            }
            fn visit_str<E>(self, s: &str) -> Result<Json, E> {
                Ok(Json::String(s.to_owned()))
            }
            fn visit_string<E>(self, s: String) -> Result<Json, E> {
                Ok(Json::String(s))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Json, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element()? {
                    items.push(item);
                }
                Ok(Json::Array(items))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Json, A::Error> {
                let mut entries = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    entries.push(entry);
                }
                Ok(Json::Object(entries))
            }
        }
        deserializer.deserialize_any(Visit)
    }
}

/// Values keyed by experiment section, in the order they were made: each
/// experiment's summary in `summary.json`, its findings in a row of
/// `sensitivity.json`. Each is read back as its own type.
#[derive(Clone, Debug, Default)]
pub struct Keyed {
    entries: Vec<(String, Entry)>,
}

/// Every experiment's figures in a run, as `summary.json` keeps them.
pub type Summaries = Keyed;

impl Keyed {
    /// Keeps `value` under `key`, replacing what it held.
    pub fn set<T: Serialize + Any + Debug + Send + Sync>(&mut self, key: &str, value: T) {
        let entry = Entry::Made(Arc::new(value));
        match self.entries.iter_mut().find(|(k, _)| k == key) {
            Some((_, e)) => *e = entry,
            None => self.entries.push((key.to_owned(), entry)),
        }
    }

    /// Drops what `key` holds.
    pub fn remove(&mut self, key: &str) {
        self.entries.retain(|(k, _)| k != key);
    }

    /// Whether `key` holds a value.
    pub fn contains(&self, key: &str) -> bool {
        self.entries.iter().any(|(k, _)| k == key)
    }

    /// The keys, in order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    /// What `key` holds, as a `T` (an error if it is not one).
    pub fn get<T: DeserializeOwned + Clone + Any>(
        &self,
        key: &str,
    ) -> Result<Option<T>, SummaryError> {
        match self.entries.iter().find(|(k, _)| k == key) {
            None => Ok(None),
            Some((_, Entry::Made(v))) => match v.as_any().downcast_ref::<T>() {
                Some(t) => Ok(Some(t.clone())),
                None => Err(SummaryError::OtherType {
                    key: key.to_owned(),
                    asked: std::any::type_name::<T>(),
                }),
            },
            Some((_, Entry::Read(v))) => serde_json::to_value(v)
                .and_then(serde_json::from_value)
                .map(Some)
                .map_err(|error| SummaryError::Unreadable {
                    key: key.to_owned(),
                    error,
                }),
        }
    }

    /// The summary of experiment `E`, if the run has one.
    pub fn of<E: Experiment>(&self) -> Result<Option<E::Summary>, SummaryError> {
        self.get::<E::Summary>(E::SECTION)
    }

    /// The findings of experiment `E`, if the reading has them.
    pub fn findings_of<E: Experiment>(&self) -> Result<Option<E::Findings>, SummaryError> {
        self.get::<E::Findings>(E::SECTION)
    }
}

/// Why a summary's or a reading's entry is not of the type asked for.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SummaryError {
    /// This run made the entry, of another type.
    #[error("`{key}` holds another type than {asked}")]
    OtherType {
        /// The entry (the experiment's section).
        key: String,
        /// The type asked for.
        asked: &'static str,
    },
    /// The entry, read from a file, is not a value of the type asked for.
    #[error("field `{key}`: {error}")]
    Unreadable {
        /// The entry.
        key: String,
        /// The decoder's error.
        error: serde_json::Error,
    },
}

impl Serialize for Keyed {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(self.entries.len()))?;
        for (key, entry) in &self.entries {
            match entry {
                Entry::Made(v) => map.serialize_entry(key, &**v)?,
                Entry::Read(v) => map.serialize_entry(key, v)?,
            }
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Keyed {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Keyed;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a map of experiment sections")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Keyed, A::Error> {
                let mut keyed = Keyed::default();
                while let Some((key, value)) = map.next_entry::<String, Json>()? {
                    keyed.entries.push((key, Entry::Read(value)));
                }
                Ok(keyed)
            }
        }
        deserializer.deserialize_map(Visit)
    }
}

/// The experiments a run knows, in the order they run and are reported.
///
/// A scenario section that no registered experiment owns is refused (with
/// the file, the line and the field).
#[derive(Clone, Default)]
pub struct Registry {
    entries: Vec<Arc<dyn Registered>>,
}

impl Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.sections()).finish()
    }
}

impl Registry {
    /// A registry of no experiments.
    pub fn new() -> Registry {
        Registry::default()
    }

    /// This registry with experiment `E` after the others.
    ///
    /// # Panics
    ///
    /// If another registered experiment owns `E`'s section or folder, or
    /// the section is one of the scenario's own settings (a mistake in the
    /// program, not in a scenario).
    #[must_use]
    pub fn with<E: Experiment>(mut self) -> Registry {
        assert!(
            !self
                .entries
                .iter()
                .any(|e| e.section() == E::SECTION || e.folder() == E::FOLDER)
                && !crate::engine::scenario::SCENARIO_FIELDS.contains(&E::SECTION),
            "section `{}` or folder `{}` is registered twice, or the section is a setting of \
             the scenario",
            E::SECTION,
            E::FOLDER
        );
        self.entries
            .push(Arc::new(Registration::<E>(std::marker::PhantomData)));
        self
    }

    /// The registered sections, in order.
    pub fn sections(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.entries.iter().map(|e| e.section())
    }

    /// The folder of the experiment of `section`, if one is registered.
    pub fn folder(&self, section: &str) -> Option<&'static str> {
        self.entry(section).map(|e| e.folder())
    }

    /// Each experiment's finding in one line ([`Experiment::headline`]),
    /// in the order they ran, with its section, for those in `summaries`
    /// that have one.
    pub fn headlines(&self, summaries: &Summaries) -> Result<Vec<(&'static str, String)>> {
        let mut lines = Vec::new();
        for entry in &self.entries {
            if let Some(line) = entry.headline(summaries)? {
                lines.push((entry.section(), line));
            }
        }
        Ok(lines)
    }

    pub(crate) fn entries(&self) -> &[Arc<dyn Registered>] {
        &self.entries
    }

    pub(crate) fn entry(&self, section: &str) -> Option<&Arc<dyn Registered>> {
        self.entries.iter().find(|e| e.section() == section)
    }
}

/// An experiment seen through its section's parsed spec.
pub(crate) trait Registered: Send + Sync {
    fn section(&self) -> &'static str;
    fn folder(&self) -> &'static str;
    fn stage(&self) -> Stage;
    fn in_shard(&self) -> bool;
    fn serves(&self) -> bool;
    fn robot(&self) -> RobotUse;
    fn varies(&self) -> bool;
    fn reads(&self) -> &'static [&'static str];
    fn parse_spanned(
        &self,
        value: toml::Spanned<toml::de::DeValue<'_>>,
    ) -> Result<Arc<dyn Any + Send + Sync>, toml::de::Error>;
    fn parse_value(
        &self,
        value: toml::Value,
    ) -> Result<Arc<dyn Any + Send + Sync>, toml::de::Error>;
    fn networks<'s>(&self, spec: &'s (dyn Any + Send + Sync)) -> Vec<(&'static str, &'s str)>;
    fn named_folder<'s>(&self, spec: &'s (dyn Any + Send + Sync)) -> Option<&'s str>;
    fn check(&self, spec: &(dyn Any + Send + Sync), plan: &Plan<'_>) -> Result<()>;
    /// Runs it, keeps its summary in `summaries` and its findings in
    /// `findings`, leaves its output's part for those after it, and returns
    /// its section of the report.
    fn run(
        &self,
        spec: &(dyn Any + Send + Sync),
        cx: &Context<'_>,
        summaries: &mut Keyed,
        findings: &mut Keyed,
        provided: &mut Provided,
    ) -> Result<String>;
    fn columns(&self) -> &'static [&'static str];
    fn cells(&self, findings: &Keyed) -> Result<Vec<String>>;
    fn tables(&self, rows: &[(&str, &Keyed)], md: &mut String) -> Result<()>;
    fn figure_columns(&self) -> Vec<String>;
    fn figure_cells(&self, findings: &Keyed) -> Result<Option<Vec<Cell>>>;
    fn headline(&self, summaries: &Keyed) -> Result<Option<String>>;
}

struct Registration<E>(std::marker::PhantomData<fn() -> E>);

impl<E: Experiment> Registration<E> {
    fn spec(spec: &(dyn Any + Send + Sync)) -> &E::Spec {
        spec.downcast_ref::<E::Spec>()
            .unwrap_or_else(|| unreachable!("section `{}` parsed as another type", E::SECTION))
    }
}

impl<E: Experiment> Registered for Registration<E> {
    fn section(&self) -> &'static str {
        E::SECTION
    }
    fn folder(&self) -> &'static str {
        E::FOLDER
    }
    fn stage(&self) -> Stage {
        E::STAGE
    }
    fn in_shard(&self) -> bool {
        E::IN_SHARD
    }
    fn serves(&self) -> bool {
        E::SERVES
    }
    fn robot(&self) -> RobotUse {
        E::ROBOT
    }
    fn varies(&self) -> bool {
        E::VARIES
    }
    fn reads(&self) -> &'static [&'static str] {
        E::READS
    }
    fn parse_spanned(
        &self,
        value: toml::Spanned<toml::de::DeValue<'_>>,
    ) -> Result<Arc<dyn Any + Send + Sync>, toml::de::Error> {
        let spec = E::Spec::deserialize(toml::de::ValueDeserializer::from(value))?;
        Ok(Arc::new(spec))
    }
    fn parse_value(
        &self,
        value: toml::Value,
    ) -> Result<Arc<dyn Any + Send + Sync>, toml::de::Error> {
        Ok(Arc::new(E::Spec::deserialize(value)?))
    }
    fn networks<'s>(&self, spec: &'s (dyn Any + Send + Sync)) -> Vec<(&'static str, &'s str)> {
        E::networks(Self::spec(spec))
    }
    fn named_folder<'s>(&self, spec: &'s (dyn Any + Send + Sync)) -> Option<&'s str> {
        E::named_folder(Self::spec(spec))
    }
    fn check(&self, spec: &(dyn Any + Send + Sync), plan: &Plan<'_>) -> Result<()> {
        E::check(Self::spec(spec), plan).map_err(ExperimentError::into_anyhow)
    }
    fn run(
        &self,
        spec: &(dyn Any + Send + Sync),
        cx: &Context<'_>,
        summaries: &mut Keyed,
        findings: &mut Keyed,
        provided: &mut Provided,
    ) -> Result<String> {
        let output = E::run(Self::spec(spec), cx).map_err(ExperimentError::into_anyhow)?;
        summaries.set(E::SECTION, E::summary(&output));
        match E::findings(&output) {
            Some(f) => findings.set(E::SECTION, f),
            None => findings.remove(E::SECTION),
        }
        let report = E::report(&output);
        E::provide(output, provided);
        Ok(report)
    }
    fn columns(&self) -> &'static [&'static str] {
        E::Findings::COLUMNS
    }
    fn cells(&self, findings: &Keyed) -> Result<Vec<String>> {
        Ok(E::Findings::cells(findings.findings_of::<E>()?.as_ref()))
    }
    fn tables(&self, rows: &[(&str, &Keyed)], md: &mut String) -> Result<()> {
        let mut own: Vec<(&str, E::Findings)> = Vec::new();
        for (name, keyed) in rows {
            if let Some(f) = keyed.findings_of::<E>()? {
                own.push((name, f));
            }
        }
        if !own.is_empty() {
            let refs: Vec<(&str, &E::Findings)> = own.iter().map(|(n, f)| (*n, f)).collect();
            E::Findings::tables(&refs, md);
        }
        Ok(())
    }
    fn figure_columns(&self) -> Vec<String> {
        E::Findings::figure_columns()
    }
    fn figure_cells(&self, findings: &Keyed) -> Result<Option<Vec<Cell>>> {
        Ok(findings.findings_of::<E>()?.map(|f| f.figure_cells()))
    }
    fn headline(&self, summaries: &Keyed) -> Result<Option<String>> {
        Ok(summaries.of::<E>()?.as_ref().and_then(E::headline))
    }
}
