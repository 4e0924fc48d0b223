//! The CSV reader: any text is parsed or refused; what it accepts is a
//! rectangle of finite values small enough that squared distances stay
//! finite.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(samples) = affcore::io::csv::parse_csv(text, Path::new("fuzz.csv")) {
        let bound = affcore::io::csv::max_magnitude(samples.dim());
        assert!(samples.len() > 0);
        assert!(
            samples.values().iter().all(|v| v.is_finite() && v.abs() <= bound),
            "an accepted value is not finite or too large"
        );
    }
});
