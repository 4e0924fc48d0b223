//! Reading sample vectors from CSV: one vector per row, comma-separated, an
//! optional header row.
//!
//! The first row is a header when none of its fields is a number. A header
//! whose first name is empty marks an index column (what pandas'
//! `DataFrame.to_csv()` writes), which is left out. Blank lines are skipped.
//! Every other problem (a ragged row, a field that is not a number, NaN or
//! infinity, a value so large that squared distances between samples would
//! overflow single precision, no data at all) is an error that names the
//! file, the line and the column, because a silently skipped or zero-filled
//! row would change what a map learns.

use std::path::{Path, PathBuf};

use affcore_gwr::Samples;

/// A CSV file that cannot be used as training data.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file cannot be read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said (shown in the message and chained as its
        /// source, so that the exit status can tell failed input apart).
        #[source]
        error: std::io::Error,
    },
    /// A row with a different number of values than the first data row.
    #[error("{path}:{line}: row has {found} values, but line {first_line} has {expected}")]
    Ragged {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Values on this line.
        found: usize,
        /// Values on the first data row.
        expected: usize,
        /// Line of the first data row.
        first_line: usize,
    },
    /// A field that is not a number, or not a finite one.
    #[error("{path}:{line}: column {column}: `{value}` is {what}")]
    Value {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 1-based column number.
        column: usize,
        /// The field's text.
        value: String,
        /// "not a number" or "not a finite number".
        what: &'static str,
    },
    /// No data rows.
    #[error("{path}: no data rows (the file is empty or holds only a header)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Reads and parses a CSV file.
pub fn read_csv(path: &Path) -> Result<Samples<f64>, CsvError> {
    let text = crate::resources::read_whole_string(path).map_err(|error| CsvError::Io {
        path: path.to_owned(),
        error,
    })?;
    parse_csv(&text, path)
}

/// Parses CSV text; `path` names the source in errors.
pub fn parse_csv(text: &str, path: &Path) -> Result<Samples<f64>, CsvError> {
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

/// The largest magnitude a value of a `dim`-dimensional sample may have:
/// the squared distance between two samples, up to `dim` (2 v)^2, then
/// stays finite in single precision (the engine's default).
pub fn max_magnitude(dim: usize) -> f64 {
    (f64::from(f32::MAX) / (4.0 * dim.max(1) as f64)).sqrt()
}
