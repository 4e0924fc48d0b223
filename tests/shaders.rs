//! Every WGSL shader in `shaders/` parses and validates with naga on the
//! CPU, and has the entry point and bindings its host code binds.

use std::path::PathBuf;

fn shaders() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("shaders/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .collect();
    files.sort();
    files
}

fn validated(path: &PathBuf) -> naga::Module {
    let text = std::fs::read_to_string(path).expect("reads");
    let module = naga::front::wgsl::parse_str(&text)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&text)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    module
}

#[test]
fn every_shader_validates() {
    let files = shaders();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().expect("name").to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bmu_batch.wgsl", "bmu_ragged.wgsl"]);
    for (path, bindings) in files.iter().zip([4usize, 6]) {
        let module = validated(path);
        assert_eq!(module.entry_points.len(), 1, "{}", path.display());
        let entry = &module.entry_points[0];
        assert_eq!(entry.name, "main");
        assert_eq!(entry.stage, naga::ShaderStage::Compute);
        assert_eq!(entry.workgroup_size, [64, 1, 1]);
        let bound = module
            .global_variables
            .iter()
            .filter(|(_, v)| v.binding.is_some())
            .count();
        assert_eq!(bound, bindings, "{}", path.display());
    }
}

#[test]
fn a_broken_shader_is_caught() {
    // The check above would fail on this: a type error naga must reject.
    let text = "@compute @workgroup_size(64) fn main() { let x: u32 = 1.5; }";
    let parsed = naga::front::wgsl::parse_str(text);
    let rejected = match parsed {
        Err(_) => true,
        Ok(module) => naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .is_err(),
    };
    assert!(rejected);
}
