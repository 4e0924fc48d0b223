//! Network files: any text is loaded or refused; a loaded network saves
//! and loads again as the same file.
#![no_main]

use std::path::Path;

use affcore::io::netfile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(net) = netfile::parse::<f32>(text, Path::new("fuzz.gwr.json")) else {
        return;
    };
    let saved = serde_json::to_string(&netfile::to_file(&net)).expect("a loaded network saves");
    let again = netfile::parse::<f32>(&saved, Path::new("again.gwr.json"))
        .expect("a saved network loads");
    assert_eq!(
        serde_json::to_string(&netfile::to_file(&again)).expect("saves"),
        saved,
        "a network changes through save and load"
    );
});
