//! `affcore gwr`: training, querying and inspecting networks, and the
//! batched search's benchmark.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore::engine::training::{TrainFigures, TrainJob, train_in_world};
use affcore::engine::{progress, threads};
use affcore::gwr::Real;
use affcore::gwr::{
    BmuOrder, ContextRule, Distance, EdgeAging, IsolatedRemoval, ParamOverrides, Preset, Pruning,
    Seeding, TrainConfig,
};
use affcore::io::csv;
use anyhow::{Result, bail};
use clap::{Args, Subcommand};

use super::{at_least_one, parse_kebab};

#[derive(Subcommand)]
pub enum GwrCommand {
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
        #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 2)]
        k: usize,
        /// Print JSON lines instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Benchmark the batched BMU search: CPU and GPU over network sizes,
    /// the crossover, and the GPU's bandwidth against its copy bandwidth.
    BenchBmu {
        /// Network sizes (neurons).
        #[arg(long, value_parser = crate::cli::whole::<usize>, value_delimiter = ',', default_values_t = [1000, 4000, 16000, 64000, 100000])]
        sizes: Vec<usize>,
        /// Values per vector.
        #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 200)]
        dim: usize,
        /// Queries per batch.
        #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 1024)]
        queries: usize,
        /// Timed repetitions (the best counts).
        #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 3)]
        repeats: usize,
        /// Time only this back-end.
        #[arg(long, value_enum)]
        backend: Option<affcore::backends::bmu::BackendChoice>,
        /// CPU threads (default: all cores).
        #[arg(long, value_parser = crate::cli::whole::<usize>)]
        threads: Option<usize>,
        /// The CPU kernel: avx512, avx2 or portable (default: the fastest
        /// this CPU supports).
        #[arg(long)]
        kernel: Option<affcore_gwr::search::batch::Kernel>,
        /// Another library's timings of the same shapes (JSON, as
        /// benches/reference/faiss_bmu.py writes them): adds its GFLOP/s and
        /// the CPU's ratio to them.
        #[arg(long)]
        peer: Option<PathBuf>,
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

#[derive(Args)]
pub struct TrainArgs {
    /// Training data: CSV, one vector per row, optional header row.
    #[arg(long)]
    data: PathBuf,
    /// Base parameters: `reference` (GDM numerics, h_T 0.1, a_T 0.95, max
    /// age 600) or `paper` (Marsland aging, per-step pruning and removal;
    /// the Perception-GWR row h_T 0.2, a_T 0.5, max age 50).
    #[arg(long, default_value = "reference", value_parser = parse_kebab::<Preset>)]
    preset: Preset,
    /// Context descriptors K (0 = plain GWR).
    #[arg(long, value_parser = crate::cli::whole::<usize>)]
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
    #[arg(long, value_parser = crate::cli::whole::<u32>)]
    max_age: Option<u32>,
    /// Largest number of neurons (default unlimited).
    #[arg(long, value_parser = crate::cli::whole::<usize>)]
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
    #[arg(long, value_parser = crate::cli::whole::<u64>, default_value_t = 0)]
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
    #[arg(long, value_parser = crate::cli::thread_count)]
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

/// Runs one `affcore gwr` command.
pub fn command(command: GwrCommand) -> Result<()> {
    match command {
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
            match affcore_gwr::file::precision_of(&model)?.as_str() {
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
            threads,
            kernel,
            peer,
            json,
        } => {
            threads::init_threads(threads);
            if dim == 0 || queries == 0 || sizes.is_empty() {
                bail!("--dim, --queries and --sizes need at least 1");
            }
            use affcore::backends::bmu::BackendChoice as B;
            let mut config = affcore::backends::bench::BenchConfig {
                sizes,
                dim,
                queries,
                repeats,
                cpu: backend != Some(B::Wgpu),
                gpu: backend != Some(B::Cpu),
                peer: None,
                kernel,
            };
            if let Some(path) = &peer {
                config.peer = Some(affcore::backends::bench::PeerResults::read(path, &config)?);
            }
            let results = affcore::backends::bench::bench(&config)?;
            if json {
                out!("{}", serde_json::to_string_pretty(&results)?);
            } else {
                print!("{}", affcore::backends::bench::table(&results));
            }
        }
        GwrCommand::Info { model } => {
            let net = affcore::io::load_network::<f64>(&model)?;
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
    }
    Ok(())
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
    affcore::engine::training::check_training(
        "--epochs",
        args.epochs,
        data.len(),
        data.dim(),
        params.max_nodes,
    )?;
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
    let bar = progress::bar(true, "epochs");
    bar.set_length(args.epochs as u64);
    let samples = data.len() as u64;
    let mut trained = train_in_world(vec![job], |done, _| bar.set_position(done / samples))?;
    bar.finish_and_clear();
    let t = trained
        .pop()
        .ok_or_else(|| super::exit::Internal("training produced no network".into()))?;
    if let Some(path) = &args.save {
        affcore_gwr::file::save(&t.network, path)?;
    }
    let figures = t.figures();
    if args.json {
        out!("{}", serde_json::to_string(&figures)?);
    } else {
        let TrainFigures {
            neurons,
            edges,
            qe_train,
            qe,
        } = figures;
        out!("neurons   {neurons}\nedges     {edges}\nqe_train  {qe_train:.6}\nqe        {qe:.6}");
    }
    Ok(())
}

fn gwr_nearest<F: Real>(model: &Path, data: &Path, k: usize, json: bool) -> Result<()> {
    let net = affcore::io::load_network::<F>(model)?;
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
