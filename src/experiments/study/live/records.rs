//! The live study's data folder: every participant's record in
//! `participants.json` (the one file the others are made from), rewritten
//! whole and atomically after each step, so that a crash or a killed
//! server loses nothing written before it; and the files an analysis
//! reads, in the simulated study's formats (`results.json`,
//! `negotiations.csv`, `report.md` with Table V) with `questionnaires.csv`
//! beside them. Withdrawal removes a participant from all of them and
//! deletes their recording.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::questionnaires::{self, ITEMS, Ratings};
use crate::error::PathError;
use crate::experiments::study::{
    Group, NegotiationRecord, NicoCounts, ParticipantRecord, StudyRun, StudySpec,
};
use crate::io::output::write_atomic;

/// The format `participants.json` declares.
pub const FORMAT: &str = "affcore-live-study/1";

/// Where a participant's session stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Under way.
    Running,
    /// Everything done, up to the debriefing.
    Complete,
    /// Stopped before the end (aborted by the experimenter, or the server
    /// stopped); what was done is kept.
    Interrupted,
}

/// One real participant.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LiveParticipant {
    /// Their pseudonym (the code they are shown at the debriefing, to
    /// withdraw with).
    pub id: String,
    /// Their number in the study (in the order they came).
    pub number: usize,
    /// Their condition group.
    pub group: Group,
    /// Whether the baseline negotiation came first.
    pub baseline_first: bool,
    /// Whether they agreed to the recording of their face and voice.
    pub consent_recording: bool,
    /// Where their session stands.
    pub status: Status,
    /// The robot's mood after the introduction round.
    pub mood_after_introduction: Option<[f64; 2]>,
    /// Their negotiations, in the order played.
    pub negotiations: Vec<NegotiationRecord>,
    /// Their questionnaires, in the order filled in.
    pub questionnaires: Vec<Ratings>,
    /// Their session's recording, relative to the data folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
    /// What their camera and microphone gave (all 0 without consent).
    #[serde(default)]
    pub perception: PerceptionCounts,
}

/// What a participant's camera and microphone gave over their session.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PerceptionCounts {
    /// Whether the page had a camera and a microphone, as it last said.
    pub camera: bool,
    /// See `camera`.
    pub microphone: bool,
    /// Why the page has none, as the browser said (denied, unplugged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_error: Option<String>,
    /// Chunks the page sent while the participant was with the robot.
    pub chunks: u64,
    /// Of those, chunks with a face found.
    pub faces: u64,
    /// Of those, chunks whose audio was louder than silence.
    pub voiced: u64,
    /// Chunks the robot perceived (a feature reached its Perception-GWR).
    pub perceived: u64,
    /// Chunks the page sent that were refused as malformed.
    pub refused: u64,
}

/// The whole of `participants.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Records {
    /// [`FORMAT`].
    pub format: String,
    /// The scenario the study runs.
    pub scenario: String,
    /// Every participant, in the order they came.
    pub participants: Vec<LiveParticipant>,
}

/// Why the data folder could not be read or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordsError {
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] PathError),
    /// `participants.json` is not a study's.
    #[error("{path}: not a live study's participants file: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The study belongs to another scenario.
    #[error(
        "{path}: the study there runs scenario `{found}`, not `{expected}` (pass another \
         --data folder)"
    )]
    OtherScenario {
        /// The file.
        path: PathBuf,
        /// Its scenario.
        found: String,
        /// This run's.
        expected: String,
    },
    /// No participant has the pseudonym.
    #[error("{path}: no participant `{id}` (the pseudonyms there: {known})")]
    NoParticipant {
        /// The file.
        path: PathBuf,
        /// The pseudonym asked for.
        id: String,
        /// Those there.
        known: String,
    },
    /// A derived file could not be made.
    #[error("{path}: {error:#}")]
    Derived {
        /// The folder.
        path: PathBuf,
        /// What failed.
        error: anyhow::Error,
    },
}

/// The data folder of a live study.
#[derive(Debug)]
pub struct DataFolder {
    dir: PathBuf,
    /// What it holds.
    pub records: Records,
}

impl DataFolder {
    /// `participants.json`'s path in `dir`.
    pub fn file(dir: &Path) -> PathBuf {
        dir.join("participants.json")
    }

    /// Opens (or starts) the study in `dir` for `scenario`. Participants
    /// left running by a server that stopped are marked interrupted.
    pub fn open(dir: &Path, scenario: &str) -> Result<DataFolder, RecordsError> {
        let records = match DataFolder::read(dir)? {
            Some(records) if records.scenario != scenario => {
                return Err(RecordsError::OtherScenario {
                    path: DataFolder::file(dir),
                    found: records.scenario,
                    expected: scenario.to_owned(),
                });
            }
            Some(records) => records,
            None => Records {
                format: FORMAT.to_owned(),
                scenario: scenario.to_owned(),
                participants: Vec::new(),
            },
        };
        std::fs::create_dir_all(dir).map_err(PathError::at(dir, "cannot create the folder"))?;
        Ok(DataFolder {
            dir: dir.to_owned(),
            records,
        })
    }

    /// Opens the study in `dir`, whichever scenario it runs; there must be
    /// one.
    pub fn open_any(dir: &Path) -> Result<DataFolder, RecordsError> {
        let path = DataFolder::file(dir);
        match DataFolder::read(dir)? {
            Some(records) => Ok(DataFolder {
                dir: dir.to_owned(),
                records,
            }),
            None => Err(PathError::at(&path, "cannot read")(std::io::Error::from(
                std::io::ErrorKind::NotFound,
            ))
            .into()),
        }
    }

    fn read(dir: &Path) -> Result<Option<Records>, RecordsError> {
        let path = DataFolder::file(dir);
        let bytes = match crate::resources::read_whole(&path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(PathError::at(&path, "cannot read")(e).into()),
        };
        let format = |reason: String| RecordsError::Format {
            path: path.clone(),
            reason,
        };
        let mut records: Records =
            serde_json::from_slice(&bytes).map_err(|e| format(e.to_string()))?;
        if records.format != FORMAT {
            return Err(format(format!(
                "field `format` = {:?}, expected {FORMAT:?}",
                records.format
            )));
        }
        for p in &mut records.participants {
            if p.status == Status::Running {
                p.status = Status::Interrupted;
            }
        }
        Ok(Some(records))
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Participants per group so far.
    pub fn group_counts(&self) -> [usize; 2] {
        let n = |g| {
            self.records
                .participants
                .iter()
                .filter(|p| p.group == g)
                .count()
        };
        [n(Group::PatientHighArousal), n(Group::ImpatientLowArousal)]
    }

    /// The participant `id`, if there is one.
    pub fn participant_mut(&mut self, id: &str) -> Option<&mut LiveParticipant> {
        self.records.participants.iter_mut().find(|p| p.id == id)
    }

    /// Writes `participants.json` and the files made from it.
    pub fn save(&self, nico: NicoCounts) -> Result<(), RecordsError> {
        let path = DataFolder::file(&self.dir);
        let json = serde_json::to_vec_pretty(&self.records).map_err(|e| RecordsError::Format {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        write_atomic(&path, &json).map_err(PathError::at(&path, "cannot write"))?;
        let derived = |error| RecordsError::Derived {
            path: self.dir.clone(),
            error,
        };
        let run = self.study_run(nico);
        let mut results = crate::experiments::study::results_of(&StudySpec::live(), &run);
        results.groups.patient_high_arousal = self.group_counts()[0];
        results.groups.impatient_low_arousal = self.group_counts()[1];
        // Real people: no simulated population.
        results.population.clear();
        crate::experiments::study::write_outputs(&self.dir, &results).map_err(derived)?;
        let sheets = self.sheets();
        let tests = questionnaires::analyse(&sheets);
        let csv = self.questionnaires_csv();
        let q = self.dir.join("questionnaires.csv");
        write_atomic(&q, csv.as_bytes()).map_err(PathError::at(&q, "cannot write"))?;
        let mut md = format!(
            "# Live study: {}\n\n{} participants ({} complete, {} interrupted); groups: \
             Patient High-arousal {}, Impatient Low-arousal {}.\n",
            self.records.scenario,
            self.records.participants.len(),
            self.count(Status::Complete),
            self.count(Status::Interrupted),
            results.groups.patient_high_arousal,
            results.groups.impatient_low_arousal,
        );
        md.push_str(&crate::experiments::study::live_table_section(&results));
        md.push_str(&self.perception_section());
        md.push_str(&questionnaires::report_section(&tests));
        let report = self.dir.join("report.md");
        write_atomic(&report, md.as_bytes()).map_err(PathError::at(&report, "cannot write"))?;
        Ok(())
    }

    /// What the participants' cameras and microphones gave.
    fn perception_section(&self) -> String {
        use std::fmt::Write as _;
        let mut md = String::from(
            "\n## Perception\n\nChunks each participant's page sent while they were with the \
             robot, those with a face found, those louder than silence, those the robot \
             perceived, and those refused as malformed.\n\n| participant | consent | camera | \
             microphone | chunks | faces | voiced | perceived | refused |\n|---|---|---|---|---|\
             ---|---|---|---|\n",
        );
        let yes = |b: bool| if b { "yes" } else { "no" };
        for p in &self.records.participants {
            let c = &p.perception;
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                p.id,
                yes(p.consent_recording),
                yes(c.camera),
                yes(c.microphone),
                c.chunks,
                c.faces,
                c.voiced,
                c.perceived,
                c.refused
            );
        }
        md
    }

    fn count(&self, status: Status) -> usize {
        self.records
            .participants
            .iter()
            .filter(|p| p.status == status)
            .count()
    }

    /// The participants as a study run (every negotiation that ended).
    pub fn study_run(&self, nico: NicoCounts) -> StudyRun {
        let participants = &self.records.participants;
        StudyRun {
            participants: participants
                .iter()
                .map(|p| ParticipantRecord {
                    participant: p.number,
                    group: p.group,
                    acceptance: "person".to_owned(),
                    style: None,
                    expressiveness: None,
                    baseline_first: p.baseline_first,
                    mood_after_introduction: p.mood_after_introduction,
                })
                .collect(),
            negotiations: participants
                .iter()
                .flat_map(|p| p.negotiations.iter().cloned())
                .collect(),
            nico,
        }
    }

    /// Every questionnaire with its participant's group.
    pub fn sheets(&self) -> Vec<(Ratings, Group)> {
        self.records
            .participants
            .iter()
            .flat_map(|p| p.questionnaires.iter().map(|r| (r.clone(), p.group)))
            .collect()
    }

    /// `questionnaires.csv`: one row per rating.
    fn questionnaires_csv(&self) -> String {
        let mut csv = String::from(
            "participant,id,group,condition,order,questionnaire,dimension,item,rating\n",
        );
        for p in &self.records.participants {
            for sheet in &p.questionnaires {
                for item in ITEMS {
                    if let Some(rating) = sheet.ratings.get(item.key) {
                        let _ = writeln!(
                            csv,
                            "{},{},{},{},{},{},{},{},{}",
                            p.number,
                            p.id,
                            match p.group {
                                Group::PatientHighArousal => "patient_high_arousal",
                                Group::ImpatientLowArousal => "impatient_low_arousal",
                            },
                            sheet.condition.key(),
                            sheet.order,
                            item.questionnaire,
                            item.dimension,
                            item.key,
                            rating
                        );
                    }
                }
            }
        }
        csv
    }

    /// Removes participant `id` everywhere: their record, their rows of
    /// every file, their recording. Returns what was removed.
    pub fn withdraw(&mut self, id: &str) -> Result<LiveParticipant, RecordsError> {
        let path = DataFolder::file(&self.dir);
        let Some(at) = self.records.participants.iter().position(|p| p.id == id) else {
            let known: Vec<&str> = self
                .records
                .participants
                .iter()
                .map(|p| p.id.as_str())
                .collect();
            return Err(RecordsError::NoParticipant {
                path,
                id: id.to_owned(),
                known: if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                },
            });
        };
        let gone = self.records.participants.remove(at);
        self.save(NicoCounts::default())?;
        if let Some(file) = &gone.recording {
            for f in [
                self.dir.join(file),
                crate::io::recording::partial_path(&self.dir.join(file)),
            ] {
                match std::fs::remove_file(&f) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(PathError::at(&f, "cannot remove")(e).into()),
                }
            }
        }
        Ok(gone)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::study::StudyCondition;
    use affcore_components::negotiation::Outcome;

    fn participant(id: &str, number: usize, group: Group) -> LiveParticipant {
        LiveParticipant {
            id: id.to_owned(),
            number,
            group,
            baseline_first: true,
            consent_recording: false,
            status: Status::Complete,
            mood_after_introduction: Some([0.1, 0.2]),
            negotiations: vec![NegotiationRecord {
                participant: number,
                group,
                condition: StudyCondition::Baseline,
                order: 1,
                outcome: Outcome::Accepted,
                rejections: 2,
                offers: vec![10.0, 20.0, 30.0],
                moods: vec![None, None, None],
            }],
            questionnaires: vec![Ratings {
                order: 1,
                condition: StudyCondition::Baseline,
                ratings: ITEMS.iter().map(|i| (i.key.to_owned(), 4)).collect(),
            }],
            recording: Some(format!("recordings/{id}.mcap")),
            perception: PerceptionCounts::default(),
        }
    }

    #[test]
    fn records_are_saved_reopened_and_withdrawn_everywhere() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut data = DataFolder::open(dir.path(), "s").expect("open");
        data.records
            .participants
            .push(participant("P-AAAA", 0, Group::PatientHighArousal));
        let mut running = participant("P-BBBB", 1, Group::ImpatientLowArousal);
        running.status = Status::Running;
        data.records.participants.push(running);
        std::fs::create_dir_all(dir.path().join("recordings")).expect("mkdir");
        std::fs::write(dir.path().join("recordings/P-AAAA.mcap"), b"x").expect("write");
        data.save(NicoCounts::default()).expect("save");
        for f in [
            "participants.json",
            "results.json",
            "negotiations.csv",
            "questionnaires.csv",
            "report.md",
        ] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
        let q = std::fs::read_to_string(dir.path().join("questionnaires.csv")).expect("csv");
        assert_eq!(q.lines().count(), 1 + 2 * ITEMS.len());
        assert!(q.contains("P-AAAA"));
        // Reopened: the running participant was interrupted by the stop.
        let mut data = DataFolder::open(dir.path(), "s").expect("reopen");
        assert_eq!(data.records.participants[1].status, Status::Interrupted);
        assert_eq!(data.group_counts(), [1, 1]);
        assert!(matches!(
            DataFolder::open(dir.path(), "other"),
            Err(RecordsError::OtherScenario { .. })
        ));
        let gone = data.withdraw("P-AAAA").expect("withdraw");
        assert_eq!(gone.number, 0);
        assert!(!dir.path().join("recordings/P-AAAA.mcap").exists());
        for f in [
            "participants.json",
            "results.json",
            "negotiations.csv",
            "questionnaires.csv",
        ] {
            let text = std::fs::read_to_string(dir.path().join(f)).expect("read");
            assert!(!text.contains("P-AAAA"), "{f} still names the participant");
        }
        let csv = std::fs::read_to_string(dir.path().join("negotiations.csv")).expect("read");
        assert_eq!(csv.lines().count(), 2, "{csv}");
        let err = data.withdraw("P-ZZZZ").expect_err("unknown");
        assert!(err.to_string().contains("P-BBBB"), "{err}");
    }

    #[test]
    fn a_foreign_file_is_refused_with_its_path() {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::write(DataFolder::file(dir.path()), b"{\"format\": \"x\"}").expect("write");
        let err = DataFolder::open(dir.path(), "s").expect_err("refused");
        assert!(err.to_string().contains("participants.json"), "{err}");
    }
}
