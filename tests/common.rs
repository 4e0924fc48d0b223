//! Fixtures shared by the test modules.

use affcore_components::gwr::Samples;

/// A data file shipped with the tests, parsed as comma-separated rows.
pub fn data(name: &str) -> Samples<f64> {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("test data file");
    let mut dim = 0;
    let mut values = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let row: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse().expect("number"))
            .collect();
        dim = row.len();
        values.extend(row);
    }
    Samples::new(dim, values).expect("rectangular data")
}
