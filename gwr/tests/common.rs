//! Fixtures shared by the test modules.

use std::path::{Path, PathBuf};

use affcore_gwr::Samples;

/// A golden data set. The files live once, in the workspace's `tests/data/`,
/// where the engine's tests, the Python package's tests and the benchmarks'
/// peers read them too.
pub fn data(name: &str) -> Samples<f64> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data")
        .join(name);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut values = Vec::new();
    let mut dim = 0;
    for record in reader.records() {
        let record = record.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        dim = record.len();
        values.extend(record.iter().map(|v| v.parse::<f64>().expect("a number")));
    }
    Samples::new(dim, values).expect("rows of one width")
}

/// The names in a folder, sorted.
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("a folder")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}
