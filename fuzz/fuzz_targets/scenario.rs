//! The scenario loader and `check`: any text is parsed and planned (every
//! field, size and section validated, data generated) or refused, within a
//! memory cap of 64 MiB so that sizes the cap cannot hold are refused.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    static INIT: std::sync::Once = std::sync::Once::new();
    INIT.call_once(|| {
        // SAFETY: set once, before any thread of the target reads it.
        unsafe { std::env::set_var(affcore::resources::MEMORY_LIMIT_VAR, "67108864") };
    });
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let dir = std::env::temp_dir().join("affcore-fuzz-scenario");
    let Ok(loaded) =
        affcore::experiments::parse_scenario(text, Path::new("fuzz.toml"), &dir)
    else {
        return;
    };
    let _ = loaded.plan(None);
});
