//! Reading sample vectors from CSV: one vector per row, an optional header
//! row, read with the `csv` crate (quoted fields, CRLF line ends and a
//! byte-order mark as spreadsheets and pandas write them). The delimiter is
//! the first of `,`, `;` and a tab that the first line holds.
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
        /// The reason (shown in the message, so not chained as a source).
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
    /// Text the CSV reader cannot read as records.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The reader's message.
        message: String,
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

/// The field delimiter of `text`: the first of `,`, `;` and a tab that its
/// first non-blank line holds (a comma when it holds none: one column).
fn delimiter(text: &str) -> u8 {
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    [b',', b';', b'\t']
        .into_iter()
        .find(|&d| first.as_bytes().contains(&d))
        .unwrap_or(b',')
}

/// Parses CSV text; `path` names the source in errors.
pub fn parse_csv(text: &str, path: &Path) -> Result<Samples<f64>, CsvError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .delimiter(delimiter(text))
        .from_reader(text.as_bytes());
    let mut values = Vec::new();
    let mut shape: Option<(usize, usize)> = None;
    let mut first_row = true;
    // Columns left out at the start of every row (a pandas index).
    let mut skip = 0;
    // Byte records: the text is UTF-8 already, and each field is read as
    // a number (or named in an error) on its own.
    let mut record = csv::ByteRecord::new();
    // Lines are counted from each record's byte offset (the reader's own
    // line count leaves out the blank lines it skips).
    let (mut counted_to, mut line) = (0, 1);
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(error) => {
                return Err(CsvError::Syntax {
                    path: path.to_owned(),
                    line: error.position().map_or(0, |p| p.line() as usize),
                    message: error.to_string(),
                });
            }
        }
        // The offset is where the reader started, before the blank lines
        // it skipped: the record starts after them.
        let bytes = text.as_bytes();
        let mut at = record.position().map_or(counted_to, |p| p.byte() as usize);
        while matches!(bytes.get(at), Some(b'\n' | b'\r')) {
            at += 1;
        }
        line += bytes[counted_to..at]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        counted_to = at;
        if record.iter().all(<[u8]>::is_empty) {
            continue;
        }
        if std::mem::take(&mut first_row) && record.iter().all(|f| number(f).is_none()) {
            skip = usize::from(record.len() > 1 && record[0].is_empty());
            continue;
        }
        let (expected, first_line) = *shape.get_or_insert((record.len(), line));
        if record.len() != expected {
            return Err(CsvError::Ragged {
                path: path.to_owned(),
                line,
                found: record.len(),
                expected,
                first_line,
            });
        }
        let largest = max_magnitude(expected - skip);
        for (column, field) in record.iter().enumerate().skip(skip) {
            let bad = |what| CsvError::Value {
                path: path.to_owned(),
                line,
                column: column + 1,
                value: String::from_utf8_lossy(field).into_owned(),
                what,
            };
            let value = number(field).ok_or_else(|| bad("not a number"))?;
            if !value.is_finite() {
                return Err(bad("not a finite number"));
            }
            if value.abs() > largest {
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

/// A field as a number, if it is one.
fn number(field: &[u8]) -> Option<f64> {
    std::str::from_utf8(field).ok()?.parse().ok()
}

/// The largest magnitude a value of a `dim`-dimensional sample may have:
/// the squared distance between two samples, up to `dim` (2 v)^2, then
/// stays finite in single precision (the engine's default).
pub fn max_magnitude(dim: usize) -> f64 {
    (f64::from(f32::MAX) / (4.0 * dim.max(1) as f64)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Samples<f64>, CsvError> {
        parse_csv(text, Path::new("t.csv"))
    }

    #[test]
    fn what_spreadsheets_and_pandas_write_is_read() {
        let plain = parse("a,b\n1,2\n3,4\n").expect("parses");
        for text in [
            // A byte-order mark and CRLF line ends (Excel's "CSV UTF-8").
            "\u{feff}a,b\r\n1,2\r\n3,4\r\n",
            // Quoted fields and names.
            "\"a\",\"b\"\n\"1\",\"2\"\n3,\"4\"\n",
            // Semicolons (spreadsheets in locales with a decimal comma), tabs.
            "a;b\n1;2\n3;4\n",
            "a\tb\n1\t2\n3\t4\n",
            // pandas' index column, blank lines and spaces around fields.
            ",a,b\n0,1,2\n\n1, 3 , 4\n   \n",
        ] {
            assert_eq!(parse(text).expect("parses"), plain, "{text:?}");
        }
    }

    #[test]
    fn errors_name_the_line_and_the_column() {
        let e = parse("1,2\n3,x\n").expect_err("refused").to_string();
        assert_eq!(e, "t.csv:2: column 2: `x` is not a number");
        let e = parse("1,2\n\n3\n").expect_err("refused").to_string();
        assert_eq!(e, "t.csv:3: row has 1 values, but line 1 has 2");
        let e = parse("\"1\",\"2,5\"\n").expect_err("refused").to_string();
        assert_eq!(e, "t.csv:1: column 2: `2,5` is not a number");
        assert!(matches!(parse("a,b\n"), Err(CsvError::Empty { .. })));
    }
}
