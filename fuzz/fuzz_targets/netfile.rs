//! Network files: any text is loaded or refused; a loaded network saves
//! and loads again as the same file.
#![no_main]

use std::path::Path;

use affcore_gwr::file;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(net) = file::parse::<f32>(text, Path::new("fuzz.gwr.json")) else {
        return;
    };
    let saved = file::to_json(&net);
    let again = file::parse::<f32>(&saved, Path::new("again.gwr.json"))
        .expect("a saved network loads");
    assert_eq!(
        file::to_json(&again),
        saved,
        "a network changes through save and load"
    );
});
