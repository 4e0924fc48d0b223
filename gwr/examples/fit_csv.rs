//! A GWR fitted to the rows of a CSV file, in a few lines: train, report,
//! save, load, query.
//!
//! ```sh
//! cargo run -p affcore-gwr --example fit_csv -- tests/data/gwr-blobs.csv
//! ```

use std::error::Error;

use affcore_gwr::{Preset, Samples, TrainConfig, quantization_error, train};

fn main() -> Result<(), Box<dyn Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: fit_csv FILE.csv (numeric rows, no header)")?;

    // Every row a sample; every value a number.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(&path)?;
    let (mut values, mut dim) = (Vec::new(), 0);
    for (i, row) in reader.records().enumerate() {
        let row = row?;
        dim = row.len();
        for (j, v) in row.iter().enumerate() {
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|e| format!("{path}: row {}, column {}: {v:?}: {e}", i + 1, j + 1))?;
            values.push(v);
        }
    }
    let samples = Samples::new(dim, values)?;

    // The GDM reference's numerics, ten shuffled epochs.
    let config = TrainConfig {
        epochs: 10,
        shuffle: true,
        seed: 7,
        ..TrainConfig::default()
    };
    let (network, epochs) = train(Preset::Reference.params(), 0, &samples, &config, |_| {})?;
    let last = epochs.last().ok_or("no epoch ran")?;
    println!(
        "{} samples of {dim} values: {} neurons, {} edges, quantisation error {:.6}",
        samples.len(),
        network.len(),
        network.edge_count(),
        last.qe_train
    );

    // Saved and loaded, the network is the same, bit for bit.
    let folder = tempfile::tempdir()?;
    let saved = folder.path().join("fitted.gwr.json");
    affcore_gwr::file::save(&network, &saved)?;
    let loaded = affcore_gwr::file::load::<f64>(&saved)?;
    assert_eq!(loaded, network);
    println!(
        "saved and loaded: the same network; error over the data {:.6}",
        quantization_error(&loaded, &samples)
    );

    // The prototype nearest the first sample.
    let first = samples.iter().next().ok_or("no samples")?;
    let (neuron, distance) = loaded.nearest_weight(first);
    println!("the first sample's nearest neuron: {neuron} (squared distance {distance:.6})");
    Ok(())
}
