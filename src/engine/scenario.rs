//! Scenario files: TOML that declares what a run builds and trains.
//!
//! Unknown fields are errors (with the field's name and line), because a
//! misspelt parameter that is silently ignored would make a run mean
//! something other than what its file says. Relative paths are resolved
//! against the scenario file's folder. See `scenarios/` for examples and
//! `docs/usage.md` for every field.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::clips::ArousalBand;
use affcore_components::decay::{INITIAL_STATE, decay_trajectory};
use affcore_components::perception::{FEATURE_DIM, FeatureSpace, labelled_features};
use affcore_components::synth::derive_seed;
use affcore_gwr::datasets::gaussian_blobs;
use affcore_gwr::{GwrParams, Network, ParamBase, ParamOverrides, Samples, Seeding, TrainConfig};
use anyhow::{Context, Result, bail};
use serde::Deserialize;

use crate::defaults::{count, number};
use crate::engine::experiment::{Experiment, Registry, RobotUse, Stage};
use crate::engine::shard::Shard;

/// The default scenario, built in so that `affcore run` works from any
/// folder; `scenarios/paper.toml` is the same file.
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/paper.toml");
/// Where the default scenario lives in a checkout.
pub const DEFAULT_SCENARIO_PATH: &str = "scenarios/paper.toml";

/// Floating-point precision of a run: `f32`, the only one a scenario
/// runs in (`f64` is refused with a pointer to `affcore gwr train
/// --precision f64`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// Single precision (sessions).
    #[default]
    F32,
    /// Double precision: refused (see the type's documentation).
    F64,
}

/// A scenario file's settings outside its experiments' sections (each
/// experiment's section is its own: [`LoadedScenario::spec`]).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name; outputs go to `runs/<name>/` by default.
    pub name: String,
    /// What the scenario is for.
    #[serde(default)]
    pub description: String,
    /// Run seed; every network derives its own seed from it and its name.
    #[serde(default)]
    pub seed: u64,
    /// Precision of the networks.
    #[serde(default)]
    pub precision: Precision,
    /// The networks to train.
    #[serde(default, rename = "network")]
    pub networks: Vec<NetworkSpec>,
    /// The networks the robot's sessions run on (the mood experiment, the
    /// study and the crowd), named once.
    #[serde(default)]
    pub robot: Option<Robot>,
    /// NICO output of the study's sessions.
    #[serde(default)]
    pub nico: Option<crate::io::nico::NicoSpec>,
    /// Recording the study's sessions to MCAP.
    #[serde(default)]
    pub recording: Option<crate::io::recording::RecordingSpec>,
    /// Other readings of the experiments' open choices, each run beside the
    /// scenario's own on the same networks (see [`crate::engine::sensitivity`]).
    #[serde(default, rename = "variant")]
    pub variants: Vec<crate::engine::sensitivity::VariantSpec>,
}

/// The keys of [`Scenario`] in a scenario file; every other top-level key
/// is an experiment's section.
pub const SCENARIO_FIELDS: [&str; 9] = [
    "name",
    "description",
    "seed",
    "precision",
    "network",
    "robot",
    "nico",
    "recording",
    "variant",
];

/// Where a scenario's stimuli come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StimulusSource {
    /// Generated clips rendered through the synthetic feature space.
    #[default]
    Generated,
    /// The `[media]` section's clips through the MCCNN.
    Media,
}

/// The `[robot]` section: the robot's Perception-GWR and its four
/// affective cores, networks of the scenario that the mood experiment, the
/// study and the crowd all run on.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// The Perception-GWR: a network trained on `features` (the study's and
    /// the crowd's simulated participants are rendered through the
    /// synthetic feature space), or, for a mood experiment alone, on
    /// `media`.
    pub perception: String,
    /// The patient time-perception core (2-d arousal-valence).
    pub patient: String,
    /// The impatient time-perception core.
    pub impatient: String,
    /// The excitatory social-conditioning core.
    pub excitatory: String,
    /// The inhibitory social-conditioning core.
    pub inhibitory: String,
}

/// The fields of [`Robot`], in its order.
pub const ROBOT_FIELDS: [&str; 5] = [
    "perception",
    "patient",
    "impatient",
    "excitatory",
    "inhibitory",
];

impl Robot {
    /// Each network with the field that names it (`robot.perception`,
    /// `robot.patient`, ...), in the order of [`ROBOT_FIELDS`].
    pub fn refs(&self) -> [(&'static str, &str); 5] {
        [
            ("robot.perception", &self.perception),
            ("robot.patient", &self.patient),
            ("robot.impatient", &self.impatient),
            ("robot.excitatory", &self.excitatory),
            ("robot.inhibitory", &self.inhibitory),
        ]
    }
}

impl LoadedScenario {
    /// The `[robot]` section, which the experiment of `section` runs on.
    pub(crate) fn robot(&self, section: &str) -> Result<&Robot> {
        self.scenario.robot.as_ref().with_context(|| {
            format!(
                "{}: section `{section}` runs the robot, and the scenario has no `[robot]` \
                 section naming its networks ({})",
                self.source.display(),
                ROBOT_FIELDS.join(", ")
            )
        })
    }
}

/// One network of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct NetworkSpec {
    /// Unique name; the saved file is `<name>.gwr.json`.
    pub name: String,
    /// Preset or paper model the parameters start from.
    pub base: ParamBase,
    /// Parameter overrides.
    #[serde(default)]
    pub params: ParamOverrides,
    /// Epochs.
    #[serde(default = "count::<{ NetworkSpec::EPOCHS }>")]
    pub epochs: usize,
    /// Reshuffle every epoch with the network's seeded RNG.
    #[serde(default)]
    pub shuffle: bool,
    /// Which samples seed the map.
    #[serde(default)]
    pub seeding: Seeding,
    /// The training data.
    pub data: DataSource,
}

impl NetworkSpec {
    /// Epochs when the scenario leaves them out.
    pub const EPOCHS: usize = 1;
}

/// Where a network's training data comes from.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DataSource {
    /// A CSV file (one vector per row, optional header).
    Csv(PathBuf),
    /// The time-perception decay `initial * exp(-tau t)`, t = 0..steps.
    Decay(DecaySpec),
    /// Gaussian blobs.
    Blobs(BlobsSpec),
    /// Synthetic 200-d fused features of arousal-valence (the stand-in for
    /// the MCCNN's features); the trained neurons are labelled by a readout
    /// fitted on other people's features.
    Features(FeaturesSpec),
    /// The fused features the MCCNN extracts from the `[media]` clips of a
    /// split; the trained neurons are labelled by the MCCNN's output layer.
    Media(MediaDataSpec),
    /// Generated clips perceived through a trained Perception-GWR: per chunk
    /// the arousal-valence labels of its winner neurons (the input of the
    /// social-conditioning core).
    Perceived(PerceivedSpec),
    /// A saved network file (a run's `<name>.gwr.json`, `affcore gwr train
    /// --save`, the Python package's `save`): the network is loaded, not
    /// trained, in the run's precision. Its parameters must be the
    /// network's (`base` with `params`), and `epochs`, `shuffle` and
    /// `seeding` do not apply.
    Network(PathBuf),
}

/// Which `[media]` clips a network trains on.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediaDataSpec {
    /// The split (`train` by default: the clips the MCCNN learnt from, as
    /// in the paper).
    #[serde(default = "train_split")]
    pub split: crate::learning::mccnn::DataSplit,
}

fn train_split() -> crate::learning::mccnn::DataSplit {
    crate::learning::mccnn::DataSplit::Train
}

/// Parameters of a perceived-clips data set.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceivedSpec {
    /// The network (earlier in the file, trained on `features`) to perceive with.
    pub through: String,
    /// Number of clips.
    pub clips: usize,
    /// The clips' arousal band: `high`, `low` or `any`.
    pub arousal: ArousalBand,
    /// Chunks of 500 ms per clip.
    #[serde(default = "count::<{ PerceivedSpec::CHUNKS }>")]
    pub chunks: usize,
    /// Winner neurons per chunk (the paper uses 2).
    #[serde(default = "count::<{ PerceivedSpec::WINNERS }>")]
    pub winners: usize,
    /// Generated clips (default), or `media`: recorded clips of the band
    /// from the `[media]` section's train and validation splits (their own
    /// lengths; `chunks` does not apply).
    #[serde(default)]
    pub source: StimulusSource,
}

impl PerceivedSpec {
    /// Chunks per clip: 8 s of 500 ms chunks.
    pub const CHUNKS: usize = 16;
    /// Winner neurons per chunk (the paper's 2).
    pub const WINNERS: usize = 2;
}

/// Parameters of a synthetic-feature data set.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeaturesSpec {
    /// Number of feature vectors.
    pub samples: usize,
    /// Number of people expressing them (in turn).
    #[serde(default = "number::<{ FeaturesSpec::PERSONS }>")]
    pub persons: u64,
}

impl FeaturesSpec {
    /// People expressing the features.
    pub const PERSONS: u64 = 24;
}

/// Parameters of a decay trajectory.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecaySpec {
    /// Decay rate tau (patient 0.01, impatient 0.08).
    pub tau: f64,
    /// Number of time steps.
    pub steps: usize,
    /// Initial state (default (0.5, 0.5)).
    #[serde(default)]
    pub initial: Option<Vec<f64>>,
}

/// Parameters of a Gaussian-blob data set.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlobsSpec {
    /// Number of blobs.
    pub centers: usize,
    /// Number of points.
    pub points: usize,
    /// Dimension.
    #[serde(default = "count::<{ BlobsSpec::DIM }>")]
    pub dim: usize,
    /// Standard deviation around each centre.
    pub spread: f64,
}

impl BlobsSpec {
    /// Dimension when the scenario leaves it out.
    pub const DIM: usize = 2;
}

/// A scenario read from a file, with the folder its paths are relative to.
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    /// Where it came from (for error messages).
    pub source: PathBuf,
    /// The folder relative paths start from.
    pub dir: PathBuf,
    /// The file's settings outside the experiments' sections.
    pub scenario: Scenario,
    /// The file's text (attached to recordings).
    pub text: String,
    /// The experiments' sections the file has, in the registry's order.
    sections: Vec<Section>,
    /// The experiments the run knows.
    pub registry: Registry,
}

/// One experiment's section: its TOML and the spec its experiment parsed
/// from it.
#[derive(Clone)]
struct Section {
    name: &'static str,
    raw: toml::Value,
    spec: Arc<dyn std::any::Any + Send + Sync>,
}

impl std::fmt::Debug for Section {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Section")
            .field("name", &self.name)
            .field("raw", &self.raw)
            .finish_non_exhaustive()
    }
}

/// Parses scenario text with the experiments of `registry`; `source`
/// names it in errors. Each section an experiment of `registry` owns is
/// parsed by it; any other key must be a setting of [`Scenario`].
///
/// ```
/// use std::path::Path;
/// use affcore::experiments::{parse_scenario, registry};
///
/// let text = r#"
/// name = "blobs"
/// [[network]]
/// name = "map"
/// base = "reference"
/// epochs = 2
/// data = { blobs = { centers = 3, points = 200, spread = 0.05 } }
/// "#;
/// let loaded = parse_scenario(text, Path::new("blobs.toml"), Path::new(".")).unwrap();
/// // Planning checks every field and makes the data, without training.
/// let planned = loaded.plan(None).unwrap();
/// assert_eq!(planned[0].name, "map");
///
/// // A misspelt field is an error that names it.
/// let bad = text.replace("epochs", "epoch");
/// let err = parse_scenario(&bad, Path::new("blobs.toml"), Path::new(".")).unwrap_err();
/// assert!(format!("{err:#}").contains("epoch"));
///
/// // The same with the registry named.
/// let again = affcore::engine::scenario::parse_scenario(
///     text, Path::new("blobs.toml"), Path::new("."), &registry()).unwrap();
/// assert_eq!(again.scenario.name, "blobs");
/// ```
pub fn parse_scenario(
    text: &str,
    source: &Path,
    dir: &Path,
    registry: &Registry,
) -> Result<LoadedScenario, ScenarioError> {
    let invalid = |mut e: toml::de::Error| {
        e.set_input(Some(text));
        invalid_scenario(e, source, registry)
    };
    let root = toml::de::DeTable::parse(text).map_err(invalid)?;
    let span = root.span();
    let mut table = root.into_inner();
    let mut found = Vec::new();
    for entry in registry.entries() {
        if let Some((_, value)) = table.remove_entry(entry.section()) {
            found.push((entry, value));
        }
    }
    let scenario = Scenario::deserialize(toml::de::Deserializer::from(toml::Spanned::new(
        span, table,
    )))
    .map_err(invalid)?;
    let mut sections = Vec::with_capacity(found.len());
    for (entry, value) in found {
        let raw = toml::Value::deserialize(toml::de::ValueDeserializer::from(value.clone()))
            .map_err(invalid)?;
        let spec = entry.parse_spanned(value).map_err(invalid)?;
        sections.push(Section {
            name: entry.section(),
            raw,
            spec,
        });
    }
    Ok(LoadedScenario::assemble(
        source, dir, text, scenario, sections, registry,
    ))
}

/// Why a scenario file cannot be read. Each message names the file, and
/// for an invalid one the line, the field and what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("{}: cannot read scenario: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The file is larger than a scenario may be ([`MAX_SCENARIO_BYTES`]).
    #[error(
        "{}: {bytes} bytes: a scenario file holds settings, at most {MAX_SCENARIO_BYTES} \
         bytes (1 MiB); put data in the CSV files it names",
        path.display()
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// Not a scenario: not TOML, an unknown section or field, or a value of
    /// the wrong type (the line and the field are in the message).
    #[error("{}: invalid scenario{hint}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why a field is unknown, where the file names what a scenario no
        /// longer has or does not know (empty otherwise).
        hint: String,
        /// The TOML reader's message, with the line.
        message: String,
        /// Where in the file (bytes), when the reader said.
        span: Option<std::ops::Range<usize>>,
    },
}

/// The most refusals [`crate::experiments::check_scenario`] reports of one
/// file.
pub const MAX_REPORTED: usize = 50;

/// What [`crate::experiments::check_scenario`] found in one file.
#[derive(Debug)]
pub struct Checked {
    /// Every invalid field, in the order they were found (each with its
    /// line, as the file has it).
    pub invalid: Vec<ScenarioError>,
    /// The scenario with those fields left out (each takes its default),
    /// when it then reads; planning it checks the values of the rest.
    pub loaded: Option<LoadedScenario>,
}

/// Reads the scenario file at `path` reporting every invalid field in one
/// pass rather than the first: each refusal that names a place in the file
/// is kept, that field (or, for a section, the whole section) is blanked
/// so that it takes its default, and the text is read again, until it
/// reads, an error names no place, blanking would break the file's syntax
/// (a value over several lines), or [`MAX_REPORTED`] are found. Blanked
/// lines stay as empty lines, so every message's line is the file's. A
/// file that cannot be read at all is the error.
pub(crate) fn check_scenario(path: &Path, registry: &Registry) -> Result<Checked, ScenarioError> {
    let mut text = scenario_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_owned();
    let mut invalid = Vec::new();
    loop {
        match parse_scenario(&text, path, &dir, registry) {
            Ok(loaded) => {
                return Ok(Checked {
                    invalid,
                    loaded: Some(loaded),
                });
            }
            Err(e) => {
                let next = match &e {
                    ScenarioError::Invalid {
                        span: Some(span),
                        message,
                        ..
                    } if !message.contains("missing field") => blank_field(&text, span.clone()),
                    _ => None,
                };
                invalid.push(e);
                match next {
                    Some(next)
                        if invalid.len() < MAX_REPORTED
                            && next != text
                            && toml::de::DeTable::parse(&next).is_ok() =>
                    {
                        text = next;
                    }
                    _ => {
                        return Ok(Checked {
                            invalid,
                            loaded: None,
                        });
                    }
                }
            }
        }
    }
}

/// `text` with the field at `span` blanked: the lines of its key and value,
/// or, where the span is a table's header, the table up to the next
/// header. Newlines stay, so lines keep their numbers.
fn blank_field(text: &str, span: std::ops::Range<usize>) -> Option<String> {
    let span = span.start.min(text.len())..span.end.min(text.len());
    let start = text.get(..span.start)?.rfind('\n').map_or(0, |i| i + 1);
    let line_end = |from: usize| text[from..].find('\n').map_or(text.len(), |i| from + i);
    let mut end = line_end(span.end.max(start));
    if text[start..].trim_start().starts_with('[') {
        while end < text.len() {
            let next = end + 1;
            if text[next..].trim_start().starts_with('[') {
                break;
            }
            end = line_end(next);
        }
    }
    let blanked: String = text[start..end].chars().filter(|&c| c == '\n').collect();
    Some(format!("{}{blanked}{}", &text[..start], &text[end..]))
}

/// Why a scenario that reads does not make a run: a setting out of range,
/// a section that names what the scenario does not have, a file it names
/// that cannot be read, or a run's option that the scenario has nothing
/// for. Nothing has been written. The message names the scenario's file,
/// the section or network, the field and the value.
#[derive(Debug, thiserror::Error)]
#[error("{error:#}")]
pub struct PlanError {
    error: anyhow::Error,
}

impl PlanError {
    /// The refusal, with the file and the field in its message.
    pub(crate) fn new(error: anyhow::Error) -> PlanError {
        PlanError { error }
    }

    /// The system's error, where the plan failed on a file that the
    /// scenario names (a data set, a network, NICO's limits) and not on a
    /// setting.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        crate::error::io_cause(self.error.as_ref())
    }
}

/// A scenario's parse error, with a hint where the file names what a
/// scenario no longer has or does not know.
fn invalid_scenario(e: toml::de::Error, source: &Path, registry: &Registry) -> ScenarioError {
    // Scenarios of earlier versions named the robot's networks in each
    // experiment's section.
    let moved = ROBOT_FIELDS
        .iter()
        .any(|f| e.message().starts_with(&format!("unknown field `{f}`")));
    let hint = if moved {
        " (the robot's networks are named once, in a `[robot]` section, not in the \
         experiments' sections)"
            .to_owned()
    } else if e.message().starts_with("unknown field")
        && e.message()
            .contains("expected one of `name`, `description`")
    {
        format!(
            " (the experiments' sections it may have: {})",
            registry
                .sections()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    } else {
        String::new()
    };
    ScenarioError::Invalid {
        path: source.to_owned(),
        hint,
        message: e.to_string(),
        span: e.span(),
    }
}

impl LoadedScenario {
    /// A scenario made from a parsed table (a variant's, with its changes);
    /// `text` is the file it came from.
    pub(crate) fn from_table(
        mut table: toml::Table,
        source: &Path,
        dir: &Path,
        text: &str,
        registry: &Registry,
    ) -> Result<LoadedScenario> {
        let mut sections = Vec::new();
        for entry in registry.entries() {
            if let Some(raw) = table.remove(entry.section()) {
                let spec = entry
                    .parse_value(raw.clone())
                    .with_context(|| format!("section `{}`", entry.section()))?;
                sections.push(Section {
                    name: entry.section(),
                    raw,
                    spec,
                });
            }
        }
        let scenario: Scenario = toml::Value::Table(table).try_into()?;
        Ok(LoadedScenario::assemble(
            source, dir, text, scenario, sections, registry,
        ))
    }

    fn assemble(
        source: &Path,
        dir: &Path,
        text: &str,
        scenario: Scenario,
        sections: Vec<Section>,
        registry: &Registry,
    ) -> LoadedScenario {
        LoadedScenario {
            source: source.to_owned(),
            dir: dir.to_owned(),
            scenario,
            text: text.to_owned(),
            sections,
            registry: registry.clone(),
        }
    }

    /// The spec of experiment `E`, if the scenario has its section (and
    /// `E` is registered).
    pub fn spec<E: Experiment>(&self) -> Option<&E::Spec> {
        self.sections
            .iter()
            .find(|s| s.name == E::SECTION)
            .and_then(|s| s.spec.downcast_ref::<E::Spec>())
    }

    /// Whether the scenario has the section `section`.
    pub fn has_section(&self, section: &str) -> bool {
        self.sections.iter().any(|s| s.name == section)
    }

    /// The TOML of section `section`, if the scenario has it.
    pub fn section_toml(&self, section: &str) -> Option<&toml::Value> {
        self.sections
            .iter()
            .find(|s| s.name == section)
            .map(|s| &s.raw)
    }

    /// The experiments' sections it has, in the registry's order.
    pub fn sections(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.sections.iter().map(|s| s.name)
    }

    /// Each registered experiment whose section the scenario has, with its
    /// spec.
    pub(crate) fn present(
        &self,
    ) -> impl Iterator<
        Item = (
            &Arc<dyn crate::engine::experiment::Registered>,
            &(dyn std::any::Any + Send + Sync),
        ),
    > + '_ {
        self.registry.entries().iter().filter_map(|e| {
            self.sections
                .iter()
                .find(|s| s.name == e.section())
                .map(|s| (e, &*s.spec))
        })
    }
}

/// The largest scenario file read: 1 MiB. A scenario holds settings, and
/// its data goes in the files it names; a larger file is refused before it
/// is parsed (TOML parsing takes about 70 times a file's size in memory).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Reads a scenario file with the experiments of `registry`.
pub(crate) fn load_scenario(
    path: &Path,
    registry: &Registry,
) -> Result<LoadedScenario, ScenarioError> {
    let text = scenario_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_owned();
    parse_scenario(&text, path, &dir, registry)
}

/// A scenario file's text, refused when it is too large or not UTF-8.
fn scenario_text(path: &Path) -> Result<String, ScenarioError> {
    let io = |error| ScenarioError::Io {
        path: path.to_owned(),
        error,
    };
    let bytes = std::fs::metadata(path).map_err(io)?.len();
    if bytes > MAX_SCENARIO_BYTES {
        return Err(ScenarioError::TooLarge {
            path: path.to_owned(),
            bytes,
        });
    }
    // Read through the same bound: a device or a pipe says nothing of its
    // size (`/dev/zero` never ends).
    let bytes = crate::resources::read_at_most(path, MAX_SCENARIO_BYTES)
        .map_err(io)?
        .map_err(|bytes| ScenarioError::TooLarge {
            path: path.to_owned(),
            bytes,
        })?;
    String::from_utf8(bytes)
        .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

/// The default scenario: `scenarios/paper.toml` if it exists here, else the
/// built-in copy, with the experiments of `registry`.
pub(crate) fn default_scenario(registry: &Registry) -> Result<LoadedScenario, ScenarioError> {
    let path = Path::new(DEFAULT_SCENARIO_PATH);
    if path.exists() {
        load_scenario(path, registry)
    } else {
        parse_scenario(
            DEFAULT_SCENARIO,
            Path::new("<built-in paper.toml>"),
            Path::new("."),
            registry,
        )
    }
}

/// Refuses a saved network that is not the one `spec` describes: the
/// file's parameters must be `params` (the spec's base with its
/// overrides), and a loaded network is not trained.
fn check_saved(spec: &NetworkSpec, net: &Network<f32>, params: &GwrParams) -> Result<()> {
    if spec.epochs != 1 || spec.shuffle || spec.seeding != Seeding::FirstTwo {
        bail!(
            "field `epochs`, `shuffle` or `seeding`: a saved network (`data.network`) is \
             loaded, not trained; leave them out"
        );
    }
    if net.params() == params {
        return Ok(());
    }
    // Every parameter and option by its file name (`options` flattened).
    let flat = |p: &GwrParams| {
        let mut map = match serde_json::to_value(p) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => serde_json::Map::new(),
        };
        if let Some(serde_json::Value::Object(options)) = map.remove("options") {
            map.extend(options);
        }
        map
    };
    let (file, wanted) = (flat(net.params()), flat(params));
    let null = serde_json::Value::Null;
    let (field, want) = wanted
        .iter()
        .find(|(k, v)| file.get(*k) != Some(*v))
        .map_or((String::new(), null.clone()), |(k, v)| {
            (k.clone(), v.clone())
        });
    bail!(
        "field `data.network`: the file's network has `{field}` = {}, but base {:?} with \
         `params` gives {want}; name the network's parameters in `params` (the file records \
         them: `affcore gwr info --model FILE`)",
        file.get(&field).unwrap_or(&null),
        spec.base.name()
    )
}

/// A network ready to train: validated parameters and loaded data.
#[derive(Clone, Debug)]
pub struct PlannedNetwork {
    /// The network's name.
    pub name: String,
    /// Its base.
    pub base: ParamBase,
    /// Its final parameters.
    pub params: GwrParams,
    /// Its data.
    pub data: PlannedData,
    /// Epochs, order and seed.
    pub config: TrainConfig,
    /// For synthetic features: label the neurons with a fitted readout.
    pub readout: Option<ReadoutPlan>,
}

/// A network's training data: ready now, or made from another network's
/// output once that network is trained.
#[derive(Clone, Debug)]
pub enum PlannedData {
    /// Samples in double precision.
    Samples(Arc<Samples<f64>>),
    /// Clips to perceive through a trained network.
    Perceived(PerceivedPlan),
    /// MCCNN features of a split of the `[media]` clips (known once the
    /// MCCNN has run).
    Media(crate::learning::mccnn::DataSplit),
    /// A saved network, loaded instead of trained, and its file as the
    /// scenario names it.
    Saved(Arc<Network<f32>>, PathBuf),
}

impl PlannedNetwork {
    /// Whether its neurons carry arousal-valence labels (trained on
    /// synthetic or media features): what a Perception-GWR needs.
    pub fn labelled(&self) -> bool {
        self.readout.is_some() || matches!(self.data, PlannedData::Media(_))
    }
}

/// Clips to perceive through a trained Perception-GWR.
#[derive(Clone, Debug)]
pub struct PerceivedPlan {
    /// The perceiving network's name.
    pub through: String,
    /// What to generate and how many winners to read.
    pub spec: PerceivedSpec,
    /// Seed of the scenario's feature space.
    pub space_seed: u64,
    /// Seed of the clips and their rendering.
    pub seed: u64,
}

/// How a network trained on synthetic features gets its labels.
#[derive(Clone, Copy, Debug)]
pub struct ReadoutPlan {
    /// Seed of the scenario's feature space.
    pub space_seed: u64,
    /// People in the training data (ids 0..persons); the readout is fitted
    /// on the next `persons` people and evaluated on 8 more.
    pub persons: u64,
    /// Seed of the readout's data.
    pub seed: u64,
}

impl LoadedScenario {
    /// Validates every network and loads its data, without training.
    /// Errors name the file, the network and the field.
    pub fn plan(&self, seed: Option<u64>) -> Result<Vec<PlannedNetwork>, PlanError> {
        self.plan_shard(seed, Shard::WHOLE)
    }

    /// [`LoadedScenario::plan`] for a run that plays only `shard` of the
    /// crowd (whose memory is then the shard's sessions').
    pub fn plan_shard(
        &self,
        seed: Option<u64>,
        shard: Shard,
    ) -> Result<Vec<PlannedNetwork>, PlanError> {
        self.plan_all(seed, shard).map_err(PlanError::new)
    }

    /// [`LoadedScenario::plan_shard`], its variants' plans included.
    fn plan_all(&self, seed: Option<u64>, shard: Shard) -> Result<Vec<PlannedNetwork>> {
        let source = self.source.display();
        let seed = seed.unwrap_or(self.scenario.seed);
        // The memory cap every size below is checked against.
        crate::resources::memory_limit_setting()?;
        self.check_output_paths()?;
        if self.scenario.precision == Precision::F64 {
            bail!(
                "{source}: field `precision` = \"f64\": scenario runs are single precision \
                 (`f32`), as the session systems and the GPU search are; `affcore gwr train \
                 --precision f64` trains a network in double precision"
            );
        }
        let mut planned: Vec<PlannedNetwork> = Vec::new();
        for spec in &self.scenario.networks {
            let network = self.plan_network(spec, &planned, seed)?;
            planned.push(network);
        }
        self.check_experiments(&planned, shard)?;
        if let Some(nico) = &self.scenario.nico {
            nico.validate()
                .with_context(|| format!("{source}: section `nico`"))?;
            nico.load_limits(&self.dir)
                .with_context(|| format!("{source}: field `nico.limits`"))?;
            if !self.has_section("study") {
                bail!(
                    "{source}: section `nico`: the scenario has no `[study]` whose sessions it would drive"
                );
            }
        }
        if self.scenario.recording.is_some() && !self.has_section("study") {
            bail!(
                "{source}: section `recording`: the scenario has no `[study]` whose sessions it would record"
            );
        }
        for variant in crate::engine::sensitivity::variants(self)? {
            variant.loaded.plan_all(Some(seed), shard)?;
        }
        Ok(planned)
    }

    /// Validates one network (`planned` are the networks before it) and
    /// loads or plans its data.
    fn plan_network(
        &self,
        spec: &NetworkSpec,
        planned: &[PlannedNetwork],
        seed: u64,
    ) -> Result<PlannedNetwork> {
        let source = self.source.display();
        let at = || format!("{source}: network `{}`", spec.name);
        if spec.name.is_empty()
            || !spec
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            bail!(
                "{source}: network name {:?} must be non-empty letters, digits, `-` or `_`",
                spec.name
            );
        }
        if planned.iter().any(|p| p.name == spec.name) {
            bail!("{}: field `name`: the name is used twice", at());
        }
        if spec.epochs == 0 {
            bail!("{}: field `epochs` = 0: must be at least 1", at());
        }
        let params = spec.params.apply(spec.base.params());
        params
            .validate()
            .with_context(|| format!("{}: field `params`", at()))?;
        let data_seed = derive_seed(seed, &format!("{}/data", spec.name));
        let data = self.plan_data(spec, planned, seed, data_seed)?;
        // The samples known now (generated or read); the others' count is
        // known once what makes them has run, and only the epochs' figures
        // are bounded here.
        let (samples, dim) = match &data {
            PlannedData::Samples(s) => (s.len(), s.dim()),
            _ => (1, 1),
        };
        super::training::check_training("epochs", spec.epochs, samples, dim, params.max_nodes)
            .map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
        if let PlannedData::Saved(net, _) = &data {
            check_saved(spec, net, &params).map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
        }
        let readout = match &spec.data {
            DataSource::Features(f) => Some(ReadoutPlan {
                space_seed: derive_seed(seed, "feature-space"),
                persons: f.persons,
                seed: derive_seed(data_seed, "readout"),
            }),
            _ => None,
        };
        Ok(PlannedNetwork {
            name: spec.name.clone(),
            base: spec.base,
            params,
            data,
            config: TrainConfig {
                epochs: spec.epochs,
                shuffle: spec.shuffle,
                seed: derive_seed(seed, &spec.name),
                seeding: spec.seeding,
            },
            readout,
        })
    }

    /// A network's data: loaded or generated now, or planned for when the
    /// network it needs (a trained Perception-GWR, the MCCNN) is ready.
    fn plan_data(
        &self,
        spec: &NetworkSpec,
        planned: &[PlannedNetwork],
        seed: u64,
        data_seed: u64,
    ) -> Result<PlannedData> {
        let source = self.source.display();
        let at = || format!("{source}: network `{}`", spec.name);
        let data = match &spec.data {
            DataSource::Perceived(p) => {
                let labelled = planned.iter().any(|n| n.name == p.through && n.labelled());
                if !labelled {
                    bail!(
                        "{}: field `data.perceived.through` = {:?}: must name an earlier \
                         network trained on `features` or `media`",
                        at(),
                        p.through
                    );
                }
                if p.source == StimulusSource::Media && !self.has_section("media") {
                    bail!(
                        "{}: field `data.perceived.source` = \"media\": the scenario has no \
                         `[media]` section",
                        at()
                    );
                }
                if p.clips == 0 || p.chunks == 0 || p.winners == 0 {
                    bail!(
                        "{}: field `data.perceived`: clips, chunks and winners must be at least 1",
                        at()
                    );
                }
                // Every chunk's winners' labels, and their copy for training
                // (generated clips; recorded ones are the media's).
                crate::resources::check_memory_of_product(
                    &[
                        ("data.perceived.clips", p.clips),
                        ("data.perceived.chunks", p.chunks),
                        ("data.perceived.winners", p.winners),
                    ],
                    48,
                )
                .with_context(at)?;
                PlannedData::Perceived(PerceivedPlan {
                    through: p.through.clone(),
                    spec: p.clone(),
                    space_seed: derive_seed(seed, "feature-space"),
                    seed: data_seed,
                })
            }
            DataSource::Network(file) => {
                let net = crate::io::load_network::<f32>(&self.dir.join(file))
                    .with_context(|| format!("{}: field `data.network`", at()))?;
                PlannedData::Saved(Arc::new(net), file.clone())
            }
            DataSource::Media(m) => {
                if !self.has_section("media") {
                    bail!(
                        "{}: field `data.media`: the scenario has no `[media]` section",
                        at()
                    );
                }
                PlannedData::Media(m.split)
            }
            source => {
                let data = self
                    .load_data(source, seed, data_seed)
                    .with_context(|| format!("{}: field `data`", at()))?;
                if data.len() < 2 {
                    bail!(
                        "{}: field `data` has {} samples; a map needs at least 2",
                        at(),
                        data.len()
                    );
                }
                PlannedData::Samples(Arc::new(data))
            }
        };
        Ok(data)
    }

    /// Refuses output paths that would leave the run's output folder: the
    /// scenario's name (the default folder `runs/<name>/`), the study's and
    /// the crowd's `folder`, the recording's `file` and NICO's `sink`
    /// (`-` is standard output) must be relative and must not climb with
    /// `..`.
    fn check_output_paths(&self) -> Result<()> {
        let source = self.source.display();
        let s = &self.scenario;
        let name = &s.name;
        if name.is_empty()
            || name == "."
            || name == ".."
            || name.contains(['/', '\\'])
            || name.chars().any(char::is_control)
        {
            bail!(
                "{source}: field `name` = {name:?}: must be a plain folder name (no `/`, `\\`, \
                 `.` or `..`), because outputs go to runs/<name>/"
            );
        }
        let mut paths: Vec<(String, &Path)> = Vec::new();
        for (entry, spec) in self.present() {
            if let Some(f) = entry.named_folder(spec) {
                paths.push((format!("{}.folder", entry.section()), Path::new(f)));
            }
        }
        if let Some(r) = &s.recording {
            paths.push(("recording.file".to_owned(), &r.file));
        }
        if let Some(sink) = s.nico.as_ref().and_then(|n| n.sink.as_deref())
            && sink != "-"
        {
            paths.push(("nico.sink".to_owned(), Path::new(sink)));
        }
        for (field, p) in paths {
            let path = p.display().to_string();
            let climbs = p.components().any(|c| {
                !matches!(
                    c,
                    std::path::Component::Normal(_) | std::path::Component::CurDir
                )
            });
            if path.is_empty() || climbs {
                bail!(
                    "{source}: field `{field}` = {path:?}: must be a path inside the output \
                     folder (relative, without `..`)"
                );
            }
        }
        Ok(())
    }

    /// The folder, inside the run's output folder, that the experiment of
    /// `section` writes into: its own sub-folder (its `FOLDER`) when the
    /// scenario has more than one experiment on the networks, unless its
    /// section names one with `folder`.
    pub fn experiment_folder(&self, section: &str) -> PathBuf {
        let Some(entry) = self.registry.entry(section) else {
            return PathBuf::new();
        };
        if let Some((_, spec)) = self.present().find(|(e, _)| e.section() == section)
            && let Some(folder) = entry.named_folder(spec)
        {
            return PathBuf::from(folder);
        }
        if entry.stage() == Stage::BeforeNetworks {
            return PathBuf::from(entry.folder());
        }
        let on_networks = self
            .present()
            .filter(|(e, _)| e.stage() == Stage::OnNetworks)
            .count();
        if on_networks > 1 {
            PathBuf::from(entry.folder())
        } else {
            PathBuf::new()
        }
    }

    /// Checks every experiment section the scenario has: the networks each
    /// names, the robot's networks' roles, then its own check.
    fn check_experiments(&self, planned: &[PlannedNetwork], shard: Shard) -> Result<()> {
        let plan = crate::engine::experiment::Plan {
            source: &self.source,
            dir: &self.dir,
            scenario: &self.scenario,
            planned,
            shard,
            loaded: self,
        };
        let source = self.source.display();
        for (entry, spec) in self.present() {
            for (field, name) in entry.networks(spec) {
                if !planned.iter().any(|p| p.name == name) {
                    bail!(
                        "{source}: field `{}.{field}` = {name:?}: no such network",
                        entry.section()
                    );
                }
            }
            if entry.robot() != RobotUse::None {
                let robot = self.robot(entry.section())?;
                self.check_roles(planned, robot, entry.robot() == RobotUse::FeaturesOrMedia)?;
            }
            entry.check(spec, &plan)?;
        }
        Ok(())
    }

    /// Checks that each network of the robot fits its role: the
    /// Perception-GWR must be trained on synthetic features (or, where
    /// `media` allows it, on MCCNN features), the cores on 2-d
    /// arousal-valence. Sections whose simulated participants are rendered
    /// through the synthetic feature space need a Perception-GWR of that
    /// space.
    pub(crate) fn check_roles(
        &self,
        planned: &[PlannedNetwork],
        robot: &Robot,
        media: bool,
    ) -> Result<()> {
        let source = self.source.display();
        for (field, name) in robot.refs() {
            let Some(network) = planned.iter().find(|p| p.name == name) else {
                bail!("{source}: field `{field}` = {name:?}: no such network");
            };
            let role = field.trim_start_matches("robot.");
            let fits = match (role, &network.data) {
                ("perception", _) => network.readout.is_some() || (media && network.labelled()),
                (_, PlannedData::Samples(data)) => data.dim() == 2,
                (_, PlannedData::Saved(network, _)) => network.dim() == 2,
                (_, PlannedData::Perceived(_)) => true,
                (_, PlannedData::Media(_)) => false,
            };
            if !fits {
                bail!(
                    "{source}: field `{field}` = {name:?}: {}",
                    if role == "perception" && media {
                        "must be a network trained on `features` or `media`"
                    } else if role == "perception" {
                        "must be a network trained on `features` (simulated participants are \
                         rendered through the synthetic feature space)"
                    } else {
                        "must be a network of 2-d arousal-valence data"
                    }
                );
            }
        }
        Ok(())
    }

    fn load_data(&self, source: &DataSource, run_seed: u64, seed: u64) -> Result<Samples<f64>> {
        match source {
            DataSource::Csv(path) => Ok(crate::io::csv::read_csv(&self.dir.join(path))?),
            DataSource::Decay(d) => {
                let initial = d.initial.clone().unwrap_or_else(|| INITIAL_STATE.to_vec());
                if initial.is_empty() {
                    bail!("`decay.initial` is empty");
                }
                // An affective state: arousal and valence lie in [-1, 1].
                if let Some((k, v)) = initial
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !(-1.0..=1.0).contains(*v))
                {
                    bail!("`decay.initial[{k}]` = {v:?}: must lie in [-1, 1] (an affective state)");
                }
                crate::resources::check_memory(
                    "data.decay.steps",
                    d.steps as u128,
                    d.steps as u128 + 1,
                    8 * initial.len() as u128,
                )?;
                if !d.tau.is_finite() || d.tau < 0.0 {
                    bail!("`decay.tau` = {}: must be a finite number >= 0", d.tau);
                }
                Ok(Samples::new(
                    initial.len(),
                    decay_trajectory(&initial, d.tau, d.steps),
                )?)
            }
            DataSource::Blobs(b) => {
                if b.dim == 0 || b.centers == 0 {
                    bail!("`blobs.dim` and `blobs.centers` must be at least 1");
                }
                if !b.spread.is_finite() || b.spread < 0.0 {
                    bail!(
                        "`blobs.spread` = {}: must be a finite number >= 0",
                        b.spread
                    );
                }
                crate::resources::check_memory(
                    "data.blobs.points",
                    b.points as u128,
                    b.points as u128,
                    8 * b.dim as u128,
                )?;
                Ok(Samples::new(
                    b.dim,
                    gaussian_blobs(b.centers, b.points, b.dim, b.spread, seed),
                )?)
            }
            DataSource::Perceived(p) => {
                bail!(
                    "perceived data needs the trained network `{}` first",
                    p.through
                )
            }
            DataSource::Media(_) => bail!("media features need the MCCNN to run first"),
            DataSource::Network(_) => bail!("a saved network is loaded, not trained on samples"),
            DataSource::Features(f) => {
                if f.persons == 0 {
                    bail!("`features.persons` = 0: must be at least 1");
                }
                // The features and their labels, and the map's copy.
                crate::resources::check_memory(
                    "data.features.samples",
                    f.samples as u128,
                    f.samples as u128,
                    2 * 8 * (FEATURE_DIM as u128 + 2),
                )?;
                let space = FeatureSpace::new(derive_seed(run_seed, "feature-space"));
                let (values, _) = labelled_features(&space, 0, f.persons, f.samples, seed);
                Ok(Samples::new(FEATURE_DIM, values)?)
            }
        }
    }
}
