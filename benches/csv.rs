//! Loading training data from CSV (run with `cargo bench --bench csv`):
//! the engine's reader (`parse_csv`, on the `csv` crate) beside the
//! hand-written split on `,` it replaced (kept here, as it was, to compare
//! against), on 20,000 rows of 200 values (the Perception-GWR's data set as
//! `DataFrame.to_csv()` writes it: a header, an index column, values with
//! 17 decimals), about 78 MB of text, and on 100,000 rows of 2 values (a
//! mood-sized data set). divan reports bytes a second.

use std::hint::black_box;
use std::path::Path;

use affcore::io::csv::{CsvError, max_magnitude, parse_csv};
use affcore_gwr::Samples;
use divan::Bencher;
use divan::counter::BytesCount;

fn main() {
    divan::main();
}

/// `rows` rows of `dim` values as pandas writes them, with its index.
fn pandas_text(rows: usize, dim: usize) -> String {
    let mut text = String::from(",");
    text.push_str(
        &(0..dim)
            .map(|c| format!("f{c}"))
            .collect::<Vec<_>>()
            .join(","),
    );
    text.push('\n');
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    for r in 0..rows {
        text.push_str(&r.to_string());
        for _ in 0..dim {
            // splitmix64, into [-1, 1): deterministic text of real width.
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            let v = (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            text.push(',');
            text.push_str(&format!("{v:.17}"));
        }
        text.push('\n');
    }
    text
}

type Parser = fn(&str, &Path) -> Result<Samples<f64>, CsvError>;

fn parse(bencher: Bencher, rows: usize, dim: usize, parser: Parser) {
    let text = pandas_text(rows, dim);
    let path = Path::new("bench.csv");
    assert_eq!(
        parser(&text, path).expect("parses"),
        parse_csv(&text, path).expect("parses")
    );
    bencher
        .counter(BytesCount::new(text.len()))
        .bench(|| parser(black_box(&text), path).expect("parses"));
}

#[divan::bench(sample_count = 10)]
fn csv_crate_20000_x_200(bencher: Bencher) {
    parse(bencher, 20_000, 200, parse_csv);
}

#[divan::bench(sample_count = 10)]
fn handwritten_20000_x_200(bencher: Bencher) {
    parse(bencher, 20_000, 200, handwritten);
}

#[divan::bench(sample_count = 20)]
fn csv_crate_100000_x_2(bencher: Bencher) {
    parse(bencher, 100_000, 2, parse_csv);
}

#[divan::bench(sample_count = 20)]
fn handwritten_100000_x_2(bencher: Bencher) {
    parse(bencher, 100_000, 2, handwritten);
}

/// The reader before the `csv` crate: each line split on `,`.
fn handwritten(text: &str, path: &Path) -> Result<Samples<f64>, CsvError> {
    let mut values = Vec::new();
    let mut shape: Option<(usize, usize)> = None;
    let mut first_row = true;
    // Columns left out at the start of every row (a pandas index).
    let mut skip = 0;
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let raw = raw.trim();
        if raw.is_empty() {
            continue;
        }
        let fields: Vec<&str> = raw.split(',').map(str::trim).collect();
        if std::mem::take(&mut first_row) && fields.iter().all(|f| f.parse::<f64>().is_err()) {
            skip = usize::from(fields.len() > 1 && fields[0].is_empty());
            continue;
        }
        let (expected, first_line) = *shape.get_or_insert((fields.len(), line));
        if fields.len() != expected {
            return Err(CsvError::Ragged {
                path: path.to_owned(),
                line,
                found: fields.len(),
                expected,
                first_line,
            });
        }
        for (column, field) in fields.iter().enumerate().skip(skip) {
            let bad = |what| CsvError::Value {
                path: path.to_owned(),
                line,
                column: column + 1,
                value: (*field).to_owned(),
                what,
            };
            let value: f64 = field.parse().map_err(|_| bad("not a number"))?;
            if !value.is_finite() {
                return Err(bad("not a finite number"));
            }
            if value.abs() > max_magnitude(expected - skip) {
                return Err(bad(
                    "too large: squared distances between samples would overflow single \
                     precision",
                ));
            }
            values.push(value);
        }
    }
    let Some((columns, _)) = shape else {
        return Err(CsvError::Empty {
            path: path.to_owned(),
        });
    };
    Samples::new(columns - skip, values).map_err(|_| CsvError::Empty {
        path: path.to_owned(),
    })
}
