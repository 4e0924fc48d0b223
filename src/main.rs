//! The `affcore` command line: scenario runner, scenario checker, and GWR
//! tools.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use affcore::components::Real;
use affcore::components::gwr::{
    BmuOrder, ContextRule, Distance, EdgeAging, IsolatedRemoval, ParamOverrides, Preset, Pruning,
    Seeding, TrainConfig,
};
use affcore::engine::runner::{RunOptions, run};
use affcore::engine::scenario::{default_scenario, load_scenario};
use affcore::engine::training::{TrainJob, train_in_world};
use affcore::engine::{progress, threads};
use affcore::io::{csv, netfile};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use serde::de::DeserializeOwned;

/// Writes a line to standard output. A closed pipe (`affcore ... | head`)
/// comes back as an error that [`main`] ends on quietly.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?;
    }};
}

#[derive(Parser)]
#[command(
    name = "affcore",
    version,
    about = "An ECS engine that gives social robots an affect-driven personality"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (default: scenarios/paper.toml) and write its outputs.
    Run {
        /// The scenario file.
        scenario: Option<PathBuf>,
        /// Output folder (default runs/<scenario name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed replacing the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long, value_parser = at_least_one)]
        threads: Option<usize>,
        /// Record the study's sessions to this MCAP file.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Play only part I of N of the crowd's sessions (0 <= I < N) and
        /// write its records for `affcore merge`.
        #[arg(long, value_parser = affcore::experiments::crowd::Shard::parse, allow_hyphen_values = true)]
        shard: Option<affcore::experiments::crowd::Shard>,
        /// The batched BMU search's back-end for the large-scale GWR
        /// experiment (default: the scenario's, else auto).
        #[arg(long, value_enum)]
        backend: Option<affcore::backends::bmu::BackendChoice>,
    },
    /// Merge the shards of a crowd run into the results one run would give.
    Merge {
        /// Output folder for results.json, sessions.csv and report.md.
        #[arg(long)]
        out: PathBuf,
        /// Shard folders (or their crowd-shard.json files), all N of them.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// Validate scenarios (fields, parameters, data) without running them.
    Check {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// GWR tools.
    #[command(subcommand)]
    Gwr(Box<GwrCommand>),
    /// The MCCNN: its data, training, evaluation and features.
    #[command(subcommand)]
    Mccnn(MccnnCommand),
}

#[derive(Subcommand)]
enum MccnnCommand {
    /// Write generated audio-visual clips with arousal-valence labels
    /// (WAV audio, PNG face frames, labels.csv).
    Synth {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Clips.
        #[arg(long, default_value_t = 200)]
        clips: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Synthetic actors (clips go to them in turn).
        #[arg(long, default_value_t = 10)]
        actors: u64,
        /// Seconds per clip.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
    /// Train the MCCNN on a folder of labelled clips (60/20/20 split by
    /// clip), writing the model and, after every epoch, MODEL.checkpoint.
    Train(Box<MccnnTrainArgs>),
    /// The CCC of arousal and valence of a model on a split of a folder.
    Eval {
        /// A trained model.
        #[arg(long)]
        model: PathBuf,
        /// A folder of labelled clips.
        #[arg(long)]
        data: PathBuf,
        /// Which clips (the held-out test split by default; `all` for data
        /// the model was not trained on).
        #[arg(long, value_enum, default_value = "test")]
        split: affcore::learning::mccnn::Split,
        /// Which channels the network is given.
        #[arg(long, value_enum, default_value = "both")]
        modalities: affcore::learning::mccnn::Modalities,
        /// The burn backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: affcore::learning::mccnn::train::Backend,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write the fused 200-d features of every chunk (features.csv, the
    /// Perception-GWR's training data) and what each row is (chunks.csv).
    Features {
        /// A trained model.
        #[arg(long)]
        model: PathBuf,
        /// A folder of labelled clips.
        #[arg(long)]
        data: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Which clips.
        #[arg(long, value_enum, default_value = "all")]
        split: affcore::learning::mccnn::Split,
        /// The burn backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: affcore::learning::mccnn::train::Backend,
    },
}

#[derive(Args)]
struct MccnnTrainArgs {
    /// A folder of labelled clips (`affcore mccnn synth` output or
    /// RAVDESS-style files).
    #[arg(long)]
    data: PathBuf,
    /// The model file to write.
    #[arg(long)]
    out: PathBuf,
    /// Passes over the training split.
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    /// Chunks per minibatch.
    #[arg(long, default_value_t = 32)]
    batch: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = 1e-3)]
    learning_rate: f64,
    /// Probability that a chunk with both modalities loses one.
    #[arg(long, default_value_t = 0.3)]
    modality_dropout: f64,
    /// Filters of the face channel's two conv layers.
    #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [8, 16])]
    face_filters: Vec<usize>,
    /// Filters of the audio channel's two conv layers.
    #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [8, 16])]
    audio_filters: Vec<usize>,
    /// Seed of the weights, the split, the shuffles and the dropouts.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Split clips (held-out clips by actors seen in training) or actors
    /// (held-out people).
    #[arg(long, value_enum, default_value = "clip")]
    split_by: affcore::learning::mccnn::data::SplitBy,
    /// Go on from OUT.checkpoint (same settings and data) instead of
    /// starting over.
    #[arg(long)]
    resume: bool,
    /// The burn backend.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: affcore::learning::mccnn::train::Backend,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum GwrCommand {
    /// Train a GWR / Gamma-GWR on a CSV file (one vector per row) in file
    /// order and print neurons, edges, qe_train and qe.
    Train(Box<TrainArgs>),
    /// Print the k nearest neurons (and their labels) of each row of a CSV.
    Nearest {
        /// A saved network.
        #[arg(long)]
        model: PathBuf,
        /// Query vectors, one per row.
        #[arg(long)]
        data: PathBuf,
        /// Neurons per query.
        #[arg(long, default_value_t = 2)]
        k: usize,
        /// Print JSON lines instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Benchmark the batched BMU search: CPU and GPU over network sizes,
    /// the crossover, and the GPU's bandwidth against its copy bandwidth.
    BenchBmu {
        /// Network sizes (neurons).
        #[arg(long, value_delimiter = ',', default_values_t = [1000, 4000, 16000, 64000, 100000])]
        sizes: Vec<usize>,
        /// Values per vector.
        #[arg(long, default_value_t = 200)]
        dim: usize,
        /// Queries per batch.
        #[arg(long, default_value_t = 1024)]
        queries: usize,
        /// Timed repetitions (the best counts).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Time only this back-end.
        #[arg(long, value_enum)]
        backend: Option<affcore::backends::bmu::BackendChoice>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Print a saved network's size and parameters as JSON.
    Info {
        /// A saved network.
        #[arg(long)]
        model: PathBuf,
    },
}

fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

fn parse_kebab<T: DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|e| e.to_string())
}

#[derive(Args)]
struct TrainArgs {
    /// Training data: CSV, one vector per row, optional header row.
    #[arg(long)]
    data: PathBuf,
    /// Base parameters: `reference` (GDM numerics, h_T 0.1, a_T 0.95, max
    /// age 600) or `paper` (Marsland aging, per-step pruning and removal;
    /// the Perception-GWR row h_T 0.2, a_T 0.5, max age 50).
    #[arg(long, default_value = "reference", value_parser = parse_kebab::<Preset>)]
    preset: Preset,
    /// Context descriptors K (0 = plain GWR).
    #[arg(long)]
    contexts: Option<usize>,
    /// Epochs.
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    epochs: usize,
    /// Insertion threshold a_T.
    #[arg(long)]
    activation_threshold: Option<f64>,
    /// Habituation threshold h_T.
    #[arg(long)]
    habituation_threshold: Option<f64>,
    /// Maximum edge age.
    #[arg(long)]
    max_age: Option<u32>,
    /// Largest number of neurons (default unlimited).
    #[arg(long)]
    max_nodes: Option<usize>,
    /// BMU learning rate epsilon_b.
    #[arg(long)]
    eps_b: Option<f64>,
    /// Neighbour learning rate epsilon_n.
    #[arg(long)]
    eps_n: Option<f64>,
    /// Context blending beta.
    #[arg(long)]
    beta: Option<f64>,
    /// BMU habituation rate tau_b.
    #[arg(long)]
    tau_b: Option<f64>,
    /// Neighbour habituation rate tau_n.
    #[arg(long)]
    tau_n: Option<f64>,
    /// Habituation constant kappa.
    #[arg(long)]
    kappa: Option<f64>,
    /// Distance: weighted-sum-norm, squared-rows (paper eq. 2), sum-of-norms.
    #[arg(long, value_parser = parse_kebab::<Distance>)]
    distance: Option<Distance>,
    /// Context rule: previous-rows (reference) or paper-eq3.
    #[arg(long, value_parser = parse_kebab::<ContextRule>)]
    context_rule: Option<ContextRule>,
    /// Edge aging: every-edge (reference) or marsland.
    #[arg(long, value_parser = parse_kebab::<EdgeAging>)]
    aging: Option<EdgeAging>,
    /// Pruning: end-of-epoch (reference) or every-step.
    #[arg(long, value_parser = parse_kebab::<Pruning>)]
    pruning: Option<Pruning>,
    /// Isolated-neuron removal: end-of-training, every-step or never.
    #[arg(long, value_parser = parse_kebab::<IsolatedRemoval>)]
    isolated: Option<IsolatedRemoval>,
    /// BMU order: habituate-then-adapt (reference) or adapt-then-habituate.
    #[arg(long, value_parser = parse_kebab::<BmuOrder>)]
    bmu_order: Option<BmuOrder>,
    /// Precision: f64 (default; golden comparisons) or f32 (sessions).
    #[arg(long, default_value = "f64", value_parser = ["f32", "f64"])]
    precision: String,
    /// Seed of the network's RNG (shuffling, random seeding).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Reshuffle the samples every epoch.
    #[arg(long)]
    shuffle: bool,
    /// Seed the map with two random samples instead of samples 0 and 1.
    #[arg(long)]
    random_seeding: bool,
    /// Save the trained network here.
    #[arg(long)]
    save: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
}

impl TrainArgs {
    fn overrides(&self) -> ParamOverrides {
        ParamOverrides {
            contexts: self.contexts,
            activation_threshold: self.activation_threshold,
            habituation_threshold: self.habituation_threshold,
            tau_b: self.tau_b,
            tau_n: self.tau_n,
            kappa: self.kappa,
            eps_b: self.eps_b,
            eps_n: self.eps_n,
            beta: self.beta,
            max_age: self.max_age,
            max_nodes: self.max_nodes,
            new_node_factor: None,
            distance: self.distance,
            context_rule: self.context_rule,
            aging: self.aging,
            pruning: self.pruning,
            isolated: self.isolated,
            bmu_order: self.bmu_order,
        }
    }
}

fn gwr_train<F: Real>(args: &TrainArgs) -> Result<()> {
    let params = args.overrides().apply(args.preset.params());
    params.validate()?;
    let data = csv::read_csv(&args.data)?;
    if data.len() < 2 {
        bail!(
            "{}: has {} rows; a map needs at least 2",
            args.data.display(),
            data.len()
        );
    }
    let data = Arc::new(data.convert::<F>());
    let job = TrainJob {
        name: "gwr".into(),
        params,
        label_dim: 0,
        data: Arc::clone(&data),
        config: TrainConfig {
            epochs: args.epochs,
            shuffle: args.shuffle,
            seed: args.seed,
            seeding: if args.random_seeding {
                Seeding::Random
            } else {
                Seeding::FirstTwo
            },
        },
    };
    let bar = progress::bar(std::io::stderr().is_terminal(), "epochs");
    bar.set_length(args.epochs as u64);
    let samples = data.len() as u64;
    let mut trained = train_in_world(vec![job], |done, _| bar.set_position(done / samples))?;
    bar.finish_and_clear();
    let t = trained.pop().context("training produced no network")?;
    if let Some(path) = &args.save {
        netfile::save(&t.network, path)?;
    }
    let (neurons, edges, qe_train, qe) =
        (t.network.len(), t.network.edge_count(), t.qe_train(), t.qe);
    if args.json {
        out!(
            "{}",
            serde_json::json!({"neurons": neurons, "edges": edges, "qe_train": qe_train, "qe": qe})
        );
    } else {
        out!("neurons   {neurons}\nedges     {edges}\nqe_train  {qe_train:.6}\nqe        {qe:.6}");
    }
    Ok(())
}

fn gwr_nearest<F: Real>(model: &Path, data: &Path, k: usize, json: bool) -> Result<()> {
    let net = netfile::load::<F>(model)?;
    let queries = csv::read_csv(data)?.convert::<F>();
    if queries.dim() != net.dim() {
        bail!(
            "{}: rows have {} values, the network {} expects {}",
            data.display(),
            queries.dim(),
            model.display(),
            net.dim()
        );
    }
    for (row, x) in queries.iter().enumerate() {
        let found = net.nearest(x, k);
        if json {
            let list: Vec<_> = found
                .iter()
                .map(|n| {
                    serde_json::json!({
                        "neuron": n.index,
                        "distance": n.distance.to_f64(),
                        "label": n.label.iter().map(|v| v.to_f64()).collect::<Vec<_>>(),
                    })
                })
                .collect();
            out!("{}", serde_json::json!({"row": row, "nearest": list}));
        } else {
            let text: Vec<String> = found
                .iter()
                .map(|n| format!("{} ({:.6}) {:?}", n.index, n.distance, n.label))
                .collect();
            out!("{row}: {}", text.join(", "));
        }
    }
    Ok(())
}

fn main_result() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scenario,
            out,
            seed,
            threads,
            record,
            shard,
            backend,
        } => {
            let used = threads::init_threads(threads);
            let loaded = match scenario {
                Some(path) => load_scenario(&path)?,
                None => default_scenario()?,
            };
            eprintln!(
                "running scenario `{}` from {} on {used} thread(s)",
                loaded.scenario.name,
                loaded.source.display()
            );
            let options = RunOptions {
                out,
                seed,
                progress: std::io::stderr().is_terminal(),
                record,
                shard,
                backend,
            };
            let (summary, dir) = run(&loaded, &options)?;
            // With NICO's commands on standard output, the summary goes to
            // standard error so that the output stays JSON lines.
            let commands_on_stdout = loaded
                .scenario
                .nico
                .as_ref()
                .and_then(|n| n.sink.as_deref())
                == Some("-");
            let say = |line: String| -> Result<()> {
                if commands_on_stdout {
                    eprintln!("{line}");
                } else {
                    out!("{line}");
                }
                Ok(())
            };
            for n in &summary.networks {
                say(format!(
                    "{:<28} neurons {:>6}  edges {:>6}  qe_train {:.6}  qe {:.6}",
                    n.name, n.neurons, n.edges, n.qe_train, n.qe
                ))?;
            }
            say(format!("outputs in {}", dir.display()))?;
        }
        Command::Merge { out, shards } => {
            let (crowd, scenario, seed, records) =
                affcore::experiments::crowd::read_shards(&shards)?;
            let results =
                affcore::experiments::crowd::crowd_results(&crowd, &scenario, seed, &records);
            affcore::experiments::crowd::write_outputs(&out, &results, &records)?;
            let report = format!(
                "# {scenario}: merged from {} shards\n{}",
                shards.len(),
                affcore::experiments::crowd::report_section(&results)
            );
            let path = out.join("report.md");
            affcore::io::output::write_atomic(&path, report.as_bytes())
                .with_context(|| format!("{}: cannot write", path.display()))?;
            out!(
                "merged {} sessions from {} shards into {}",
                records.len(),
                shards.len(),
                out.display()
            );
        }
        Command::Check { scenarios } => {
            for path in scenarios {
                let loaded = load_scenario(&path)?;
                let planned = loaded.plan(None)?;
                out!(
                    "{}: ok (scenario `{}`, {} network(s))",
                    path.display(),
                    loaded.scenario.name,
                    planned.len()
                );
            }
        }
        Command::Mccnn(MccnnCommand::Synth {
            out,
            clips,
            seed,
            actors,
            seconds,
        }) => {
            threads::init_threads(None);
            let summary = affcore::io::media::write_synthetic(&out, clips, seed, actors, seconds)?;
            out!(
                "wrote {} clips of {} s by {} actors; labels in {}",
                summary.clips,
                summary.seconds,
                summary.actors,
                summary.labels.display()
            );
        }
        Command::Mccnn(MccnnCommand::Train(args)) => mccnn_train(&args)?,
        Command::Mccnn(MccnnCommand::Eval {
            model,
            data,
            split,
            modalities,
            backend,
            json,
        }) => {
            threads::init_threads(None);
            let scores = affcore::learning::mccnn::train::evaluate_on(
                &model, &data, split, modalities, backend,
            )?;
            if json {
                out!("{}", serde_json::to_string_pretty(&scores)?);
            } else {
                out!(
                    "{}: CCC arousal {:.4}, valence {:.4} on {} clips ({} chunks, {split:?} split, {modalities:?})",
                    data.display(),
                    scores.ccc_arousal,
                    scores.ccc_valence,
                    scores.clips,
                    scores.chunks
                );
            }
        }
        Command::Mccnn(MccnnCommand::Features {
            model,
            data,
            out,
            split,
            backend,
        }) => {
            threads::init_threads(None);
            let rows = affcore::learning::mccnn::train::write_features(
                &model, &data, split, &out, backend,
            )?;
            out!(
                "wrote {rows} feature rows to {} and {}",
                out.join("features.csv").display(),
                out.join("chunks.csv").display()
            );
        }
        Command::Gwr(gwr) => match *gwr {
            GwrCommand::Train(args) => {
                threads::init_threads(args.threads);
                match args.precision.as_str() {
                    "f32" => gwr_train::<f32>(&args)?,
                    _ => gwr_train::<f64>(&args)?,
                }
            }
            GwrCommand::Nearest {
                model,
                data,
                k,
                json,
            } => {
                threads::init_threads(None);
                match netfile::precision_of(&model)?.as_str() {
                    "f32" => gwr_nearest::<f32>(&model, &data, k, json)?,
                    _ => gwr_nearest::<f64>(&model, &data, k, json)?,
                }
            }
            GwrCommand::BenchBmu {
                sizes,
                dim,
                queries,
                repeats,
                backend,
                json,
            } => {
                threads::init_threads(None);
                if dim == 0 || queries == 0 || sizes.is_empty() {
                    bail!("--dim, --queries and --sizes need at least 1");
                }
                use affcore::backends::bmu::BackendChoice as B;
                let config = affcore::backends::bench::BenchConfig {
                    sizes,
                    dim,
                    queries,
                    repeats,
                    cpu: backend != Some(B::Wgpu),
                    gpu: backend != Some(B::Cpu),
                };
                let results = affcore::backends::bench::bench(&config)?;
                if json {
                    out!("{}", serde_json::to_string_pretty(&results)?);
                } else {
                    print!("{}", affcore::backends::bench::table(&results));
                }
            }
            GwrCommand::Info { model } => {
                let net = netfile::load::<f64>(&model)?;
                let info = serde_json::json!({
                    "neurons": net.len(),
                    "edges": net.edge_count(),
                    "dim": net.dim(),
                    "contexts": net.contexts(),
                    "label_dim": net.label_dim(),
                    "params": net.params(),
                });
                out!("{}", serde_json::to_string_pretty(&info)?);
            }
        },
    }
    Ok(())
}

fn mccnn_train(args: &MccnnTrainArgs) -> Result<()> {
    use affcore::learning::mccnn::train::TrainProgress;
    threads::init_threads(None);
    let pair = |v: &[usize]| [v[0], v[1]];
    let config = affcore::learning::mccnn::TrainConfig {
        architecture: affcore::learning::mccnn::Architecture {
            face_filters: pair(&args.face_filters),
            audio_filters: pair(&args.audio_filters),
        },
        epochs: args.epochs,
        batch: args.batch,
        learning_rate: args.learning_rate,
        modality_dropout: args.modality_dropout,
        seed: args.seed,
        split_by: args.split_by,
    };
    config.validate()?;
    let device = args.backend.device()?;
    let loading = std::time::Instant::now();
    let data = affcore::learning::mccnn::Dataset::load(&args.data)?;
    let load_seconds = loading.elapsed().as_secs_f64();
    let bar = progress::bar(!args.json && std::io::stderr().is_terminal(), "batches");
    let trained = affcore::learning::mccnn::train::train_on(
        &data,
        &config,
        &args.out,
        args.resume,
        &device,
        |p| match p {
            TrainProgress::Start(n) => bar.set_length(n),
            TrainProgress::Batch => bar.inc(1),
            TrainProgress::Epoch(r) => bar.println(format!(
                "epoch {}: loss {:.4}, validation CCC arousal {:.4}, valence {:.4}",
                r.epoch, r.loss, r.validation[0], r.validation[1]
            )),
        },
    )?;
    bar.finish_and_clear();
    let t = &trained.model.header.training;
    if args.json {
        let out = serde_json::json!({
            "model": args.out,
            "clips": data.clips.len(),
            "train_chunks": trained.train_chunks,
            "validation_chunks": trained.validation_chunks,
            "epochs": t.epochs_done,
            "resumed_from": trained.resumed_from,
            "best_epoch": t.best_epoch,
            "load_seconds": load_seconds,
            "train_seconds": trained.seconds,
            "test": trained.test,
        });
        out!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        out!(
            "{}: {} epochs ({} this run, {:.1} s; data read in {:.1} s), kept epoch {}; \
             held-out CCC arousal {:.4}, valence {:.4} on {} clips",
            args.out.display(),
            t.epochs_done,
            t.epochs_done - trained.resumed_from,
            trained.seconds,
            load_seconds,
            t.best_epoch,
            trained.test.ccc_arousal,
            trained.test.ccc_valence,
            trained.test.clips
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match main_result() {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of standard output has gone (`| head`): nothing is lost.
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
