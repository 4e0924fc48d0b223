//! `affcore mccnn`: the MCCNN's data, training, evaluation and features.

use std::path::PathBuf;

use affcore::engine::{progress, threads};
use anyhow::Result;
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum MccnnCommand {
    /// Write generated audio-visual clips with arousal-valence labels
    /// (WAV audio, PNG face frames, labels.csv).
    Synth {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Clips.
        #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 200)]
        clips: usize,
        /// Seed.
        #[arg(long, value_parser = crate::cli::whole::<u64>, default_value_t = 0)]
        seed: u64,
        /// Synthetic actors (clips go to them in turn).
        #[arg(long, value_parser = crate::cli::whole::<u64>, default_value_t = 10)]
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
        split: affcore::learning::mccnn::DataSplit,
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
        split: affcore::learning::mccnn::DataSplit,
        /// The burn backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: affcore::learning::mccnn::train::Backend,
    },
}

#[derive(Args)]
pub struct MccnnTrainArgs {
    /// A folder of labelled clips (`affcore mccnn synth` output or
    /// RAVDESS-style files).
    #[arg(long)]
    data: PathBuf,
    /// The model file to write.
    #[arg(long)]
    out: PathBuf,
    /// Passes over the training split.
    #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 30)]
    epochs: usize,
    /// Chunks per minibatch.
    #[arg(long, value_parser = crate::cli::whole::<usize>, default_value_t = 32)]
    batch: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = 1e-3)]
    learning_rate: f64,
    /// Probability that a chunk with both modalities loses one.
    #[arg(long, default_value_t = 0.3)]
    modality_dropout: f64,
    /// Filters of the face channel's two conv layers (two numbers: 8,16).
    #[arg(long, value_parser = crate::cli::whole::<usize>, value_delimiter = ',', default_values_t = [8, 16])]
    face_filters: Vec<usize>,
    /// Filters of the audio channel's two conv layers (two numbers: 8,16).
    #[arg(long, value_parser = crate::cli::whole::<usize>, value_delimiter = ',', default_values_t = [8, 16])]
    audio_filters: Vec<usize>,
    /// Seed of the weights, the split, the shuffles and the dropouts.
    #[arg(long, value_parser = crate::cli::whole::<u64>, default_value_t = 0)]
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

/// Runs one `affcore mccnn` command.
pub fn command(command: MccnnCommand) -> Result<()> {
    match command {
        MccnnCommand::Synth {
            out,
            clips,
            seed,
            actors,
            seconds,
        } => {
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
        MccnnCommand::Train(args) => train(&args)?,
        MccnnCommand::Eval {
            model,
            data,
            split,
            modalities,
            backend,
            json,
        } => {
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
        MccnnCommand::Features {
            model,
            data,
            out,
            split,
            backend,
        } => {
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
    }
    Ok(())
}

/// `affcore mccnn train`: trains (or resumes) a model and prints its
/// held-out scores.
fn train(args: &MccnnTrainArgs) -> Result<()> {
    use affcore::learning::mccnn::train::TrainProgress;
    // SIGTERM and SIGINT stop the training at its next batch; the last
    // epoch's checkpoint is whole for --resume.
    affcore::stop::install_handlers()?;
    threads::init_threads(None);
    let pair = |flag: &str, v: &[usize]| -> Result<[usize; 2]> {
        match v {
            &[a, b] => Ok([a, b]),
            _ => anyhow::bail!(
                "--{flag} {}: two numbers expected (the two conv layers' filters, e.g. 8,16)",
                v.iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(",")
            ),
        }
    };
    let config = affcore::learning::mccnn::MccnnConfig {
        architecture: affcore::learning::mccnn::Architecture {
            face_filters: pair("face-filters", &args.face_filters)?,
            audio_filters: pair("audio-filters", &args.audio_filters)?,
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
    let bar = progress::bar(!args.json, "batches");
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
