//! The house rules: every scenario field documented, no unit test in a
//! crate that never builds its tests, summaries that read back as their
//! types, and the experiments behind one interface.

use std::path::Path;

use affcore::engine::runner::{RunOptions, RunSummary, run};
use affcore::engine::scenario::{NetworkSpec, Robot, Scenario};
use affcore::experiments::crowd::Crowd;
use affcore::experiments::mood::Mood;
use affcore::experiments::pretrain::Pretrain;
use affcore::experiments::study::Study;
use affcore::experiments::{load_scenario, parse_scenario, registry};
use serde::de::{self, Deserialize, Deserializer, Visitor};

use crate::common::{data_path, temp_dir};

/// A deserializer that records the field names a struct asks for.
struct FieldNames<'a>(&'a mut Vec<&'static str>);

impl<'de> Deserializer<'de> for FieldNames<'_> {
    type Error = de::value::Error;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not a struct"))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Self::Error> {
        self.0.extend_from_slice(fields);
        Err(de::Error::custom("fields recorded"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
        byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map
        enum identifier ignored_any
    }
}

/// The serialised field names of `T`.
fn fields_of<T: for<'de> Deserialize<'de>>() -> Vec<&'static str> {
    let mut names = Vec::new();
    let _ = T::deserialize(FieldNames(&mut names));
    assert!(
        !names.is_empty(),
        "{} is not a struct",
        std::any::type_name::<T>()
    );
    names
}

/// The scenario-file example of docs/usage.md, by section: the top level
/// under "", every `[section]` (or `[[section]]`) under its name.
fn documented_sections() -> Vec<(String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/usage.md");
    let text = std::fs::read_to_string(&path).expect("docs/usage.md");
    let start = text
        .find("## Scenario files")
        .expect("a scenario-files section");
    let block = &text[start..];
    let open = block.find("```toml\n").expect("a TOML example") + 8;
    let close = open + block[open..].find("```").expect("its end");
    let mut sections = vec![(String::new(), String::new())];
    for line in block[open..close].lines() {
        let header = line.trim_start();
        if header.starts_with('[') {
            let name = header
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or_default()
                .to_owned();
            sections.push((name, String::new()));
        }
        let last = sections.last_mut().expect("a section");
        last.1.push_str(line);
        last.1.push('\n');
    }
    sections
}

fn is_documented(sections: &[(String, String)], section: &str, field: &str) -> bool {
    let own = sections
        .iter()
        .filter(|(name, _)| name == section)
        .any(|(_, text)| {
            text.lines().any(|line| {
                let line = line.trim_start().trim_start_matches('#').trim_start();
                line.strip_prefix(field)
                    .is_some_and(|rest| rest.trim_start().starts_with('='))
                    || line.contains(&format!(" {field} ="))
                    || line.contains(&format!("{{ {field} ="))
            })
        });
    let sub_table = sections
        .iter()
        .any(|(name, _)| *name == format!("{section}.{field}"));
    let top_level_section = section.is_empty() && sections.iter().any(|(name, _)| name == field);
    own || sub_table || top_level_section
}

#[test]
fn every_field_of_a_scenario_section_is_documented_in_the_usage_reference() {
    use affcore::engine::sensitivity::VariantSpec;
    use affcore::experiments::crowd::CrowdSpec;
    use affcore::experiments::large_gwr::LargeGwrSpec;
    use affcore::experiments::media::MediaSpec;
    use affcore::experiments::mood::MoodExperimentSpec;
    use affcore::experiments::pretrain::PretrainSpec;
    use affcore::experiments::study::StudySpec;
    use affcore::io::nico::NicoSpec;
    use affcore::io::recording::RecordingSpec;
    let sections = documented_sections();
    let tables: [(&str, Vec<&'static str>); 12] = [
        ("", fields_of::<Scenario>()),
        ("network", fields_of::<NetworkSpec>()),
        ("robot", fields_of::<Robot>()),
        ("media", fields_of::<MediaSpec>()),
        ("mood-experiment", fields_of::<MoodExperimentSpec>()),
        ("pretrain", fields_of::<PretrainSpec>()),
        ("study", fields_of::<StudySpec>()),
        ("crowd", fields_of::<CrowdSpec>()),
        ("nico", fields_of::<NicoSpec>()),
        ("recording", fields_of::<RecordingSpec>()),
        ("large-gwr", fields_of::<LargeGwrSpec>()),
        ("variant", fields_of::<VariantSpec>()),
    ];
    let missing: Vec<String> = tables
        .iter()
        .flat_map(|(section, fields)| {
            fields
                .iter()
                .filter(|field| !is_documented(&sections, section, field))
                .map(move |field| format!("[{section}] {field}"))
        })
        .collect();
    assert!(
        missing.is_empty(),
        "fields missing from docs/usage.md's scenario example: {missing:?}"
    );
}

#[test]
fn the_field_check_finds_an_undocumented_field() {
    let sections = documented_sections();
    assert!(is_documented(&sections, "study", "watch"));
    assert!(is_documented(&sections, "network", "params"));
    assert!(!is_documented(&sections, "study", "no-such-field"));
    assert!(!is_documented(&sections, "nico", "watch"));
}

#[test]
fn no_unit_test_hides_in_a_crate_where_it_would_never_run() {
    // Unit tests sit at the bottom of their files; a crate whose `[lib]`
    // says `test = false` would compile them never, so such a crate must
    // have none.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    for (manifest, sources) in [
        ("Cargo.toml", "src"),
        ("gwr/Cargo.toml", "gwr/src"),
        ("components/Cargo.toml", "components/src"),
        ("systems/Cargo.toml", "systems/src"),
        ("python/Cargo.toml", "python/src"),
    ] {
        let text = std::fs::read_to_string(root.join(manifest)).expect("a manifest");
        let manifest: toml::Table = toml::from_str(&text).expect("a manifest parses");
        let tested = manifest
            .get("lib")
            .and_then(|lib| lib.get("test"))
            .and_then(toml::Value::as_bool)
            .unwrap_or(true);
        if tested {
            continue;
        }
        let mut stack = vec![root.join(sources)];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).expect("a source folder") {
                let path = entry.expect("an entry").path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    let text = std::fs::read_to_string(&path).expect("a source file");
                    if text.contains("#[test]") || text.contains("#[cfg(test)]") {
                        found.push(path.display().to_string());
                    }
                }
            }
        }
    }
    assert!(found.is_empty(), "unit tests that never run: {found:?}");
}

#[test]
fn every_registered_experiment_has_a_section_and_a_folder_of_its_own() {
    let registry = registry();
    let sections: Vec<&str> = registry.sections().collect();
    let scenario_fields = fields_of::<Scenario>();
    for (i, section) in sections.iter().enumerate() {
        assert!(
            !scenario_fields.contains(section),
            "`{section}` is a setting of the scenario, not an experiment's section"
        );
        let folder = registry.folder(section).expect("a folder");
        assert!(
            sections[..i]
                .iter()
                .all(|s| s != section && registry.folder(s) != Some(folder)),
            "`{section}` or `{folder}` registered twice"
        );
    }
}

#[test]
fn a_run_summary_reads_back_as_its_type_and_writes_the_same_bytes() {
    let loaded = load_scenario(&data_path("sensitivity-small.toml")).expect("loads");
    let out = temp_dir("summary-type");
    let (summary, dir) = run(
        &loaded,
        &RunOptions {
            out: Some(out.clone()),
            ..RunOptions::default()
        },
    )
    .expect("runs");
    let bytes = std::fs::read(dir.join("summary.json")).expect("summary.json");
    let read: RunSummary = serde_json::from_slice(&bytes).expect("reads back as a RunSummary");
    assert_eq!(serde_json::to_vec_pretty(&read).expect("writes"), bytes);
    let experiments = &read.experiments;
    assert_eq!(
        experiments.keys().collect::<Vec<_>>(),
        ["mood-experiment", "pretrain", "study", "crowd"],
        "each experiment's figures under its section, in the order they ran"
    );
    let study = experiments
        .of::<Study>()
        .expect("a study summary")
        .expect("the study's figures");
    let made = summary.experiments.of::<Study>().expect("a study summary");
    assert_eq!(study.participants, made.map_or(0, |s| s.participants));
    assert!(experiments.of::<Mood>().expect("reads").is_some());
    assert!(experiments.of::<Pretrain>().expect("reads").is_some());
    // A section's figures read as another experiment's type are an error
    // that names the section.
    let wrong = experiments.get::<affcore::experiments::pretrain::PretrainSummary>("study");
    assert!(format!("{:#}", wrong.expect_err("refused")).contains("study"));
    let crowd = experiments
        .of::<Crowd>()
        .expect("reads")
        .expect("the crowd's figures");
    assert!(crowd.results.is_some() && crowd.shard.is_none());
    let rows = &read.sensitivity.as_ref().expect("the variants' rows").rows;
    assert_eq!(rows.len(), 1 + loaded.scenario.variants.len());
    assert_eq!(rows[0].variant, "default");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_double_precision_scenario_is_refused_with_the_way_to_double_precision() {
    let text = "name = \"f64\"\nprecision = \"f64\"\n";
    let loaded = parse_scenario(text, Path::new("f64.toml"), Path::new(".")).expect("parses");
    let err = format!("{:#}", loaded.plan(None).expect_err("refused"));
    assert!(
        err.contains("f64.toml")
            && err.contains("`precision` = \"f64\"")
            && err.contains("gwr train"),
        "{err}"
    );
}

/// The README's layout table lists every top-level folder of the tree, and
/// only those (a folder that `.gitignore` names, or `.git`, is not part of
/// the tree); the README stays a front door.
#[test]
fn the_readme_layout_is_the_tree() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    assert!(
        readme.lines().count() <= 200,
        "README.md has {} lines: detail belongs in docs/",
        readme.lines().count()
    );
    let start = readme.find("<!-- layout:").expect("a layout table");
    let end = readme.find("<!-- /layout -->").expect("its end");
    let mut listed: Vec<String> = readme[start..end]
        .lines()
        .filter_map(|line| line.strip_prefix("| `"))
        .filter_map(|rest| rest.split_once("/` |"))
        .map(|(name, _)| name.to_owned())
        .collect();
    listed.sort();
    let ignored = std::fs::read_to_string(root.join(".gitignore")).expect(".gitignore");
    let ignored: Vec<&str> = ignored
        .lines()
        .map(|l| l.trim().trim_end_matches('/'))
        .filter(|l| !l.is_empty() && !l.contains('/') && !l.contains('*'))
        .collect();
    let mut tree: Vec<String> = std::fs::read_dir(root)
        .expect("the checkout")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.is_dir())
        .filter_map(|p| Some(p.file_name()?.to_string_lossy().into_owned()))
        .filter(|name| name != ".git" && !ignored.contains(&name.as_str()))
        .collect();
    tree.sort();
    assert_eq!(listed, tree, "README.md's layout table against the tree");
}
