//! The three questionnaires a participant fills in after each
//! sub-condition (the paper's "3-part questionnaire"): GODSPEED
//! (Bartneck et al., 2009), Mind Perception (Gray, Gray and Wegner, 2007)
//! and Asch's impressions of personality (Asch, 1946), every item a
//! five-point rating; and their analysis as the paper's: one-sided
//! Mann-Whitney U tests of the two personalities' ratings (alternative:
//! Impatient Low-arousal rated higher), after a two-sided test of the two
//! groups' baseline ratings.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use affcore_components::stats::{Alternative, Method, mann_whitney_u};
use serde::{Deserialize, Serialize};

use crate::experiments::study::StudyCondition;

/// The points of every rating scale.
pub const SCALE: u8 = 5;

/// One rated item.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Item {
    /// Unique key (`questionnaire.dimension.trait`), the column the
    /// ratings are kept under.
    pub key: &'static str,
    /// `godspeed`, `mind_perception` or `asch`.
    pub questionnaire: &'static str,
    /// The dimension the item measures (GODSPEED's five, Mind
    /// Perception's agency and experience, Asch's traits).
    pub dimension: &'static str,
    /// The anchor of 1.
    pub low: &'static str,
    /// The anchor of 5 (the trait the paper names).
    pub high: &'static str,
    /// What the participant is asked, where a pair of anchors is not
    /// enough (Mind Perception's capacities).
    pub prompt: Option<&'static str>,
}

const fn pair(
    key: &'static str,
    q: &'static str,
    d: &'static str,
    low: &'static str,
    high: &'static str,
) -> Item {
    Item {
        key,
        questionnaire: q,
        dimension: d,
        low,
        high,
        prompt: None,
    }
}

const fn capacity(key: &'static str, d: &'static str, prompt: &'static str) -> Item {
    Item {
        key,
        questionnaire: "mind_perception",
        dimension: d,
        low: "not at all",
        high: "very much",
        prompt: Some(prompt),
    }
}

/// Every item, in the order the page shows them: GODSPEED's 24 semantic
/// differentials (its five series), the six capacities of Mind Perception
/// the paper names, and the ten of Asch's trait pairs the paper rates.
pub const ITEMS: &[Item] = &[
    pair(
        "godspeed.anthropomorphism.natural",
        "godspeed",
        "anthropomorphism",
        "Fake",
        "Natural",
    ),
    pair(
        "godspeed.anthropomorphism.humanlike",
        "godspeed",
        "anthropomorphism",
        "Machinelike",
        "Humanlike",
    ),
    pair(
        "godspeed.anthropomorphism.conscious",
        "godspeed",
        "anthropomorphism",
        "Unconscious",
        "Conscious",
    ),
    pair(
        "godspeed.anthropomorphism.lifelike",
        "godspeed",
        "anthropomorphism",
        "Artificial",
        "Lifelike",
    ),
    pair(
        "godspeed.anthropomorphism.elegant",
        "godspeed",
        "anthropomorphism",
        "Moving rigidly",
        "Moving elegantly",
    ),
    pair(
        "godspeed.animacy.alive",
        "godspeed",
        "animacy",
        "Dead",
        "Alive",
    ),
    pair(
        "godspeed.animacy.lively",
        "godspeed",
        "animacy",
        "Stagnant",
        "Lively",
    ),
    pair(
        "godspeed.animacy.organic",
        "godspeed",
        "animacy",
        "Mechanical",
        "Organic",
    ),
    pair(
        "godspeed.animacy.lifelike",
        "godspeed",
        "animacy",
        "Artificial",
        "Lifelike",
    ),
    pair(
        "godspeed.animacy.interactive",
        "godspeed",
        "animacy",
        "Inert",
        "Interactive",
    ),
    pair(
        "godspeed.animacy.responsive",
        "godspeed",
        "animacy",
        "Apathetic",
        "Responsive",
    ),
    pair(
        "godspeed.likeability.like",
        "godspeed",
        "likeability",
        "Dislike",
        "Like",
    ),
    pair(
        "godspeed.likeability.friendly",
        "godspeed",
        "likeability",
        "Unfriendly",
        "Friendly",
    ),
    pair(
        "godspeed.likeability.kind",
        "godspeed",
        "likeability",
        "Unkind",
        "Kind",
    ),
    pair(
        "godspeed.likeability.pleasant",
        "godspeed",
        "likeability",
        "Unpleasant",
        "Pleasant",
    ),
    pair(
        "godspeed.likeability.nice",
        "godspeed",
        "likeability",
        "Awful",
        "Nice",
    ),
    pair(
        "godspeed.intelligence.competent",
        "godspeed",
        "perceived_intelligence",
        "Incompetent",
        "Competent",
    ),
    pair(
        "godspeed.intelligence.knowledgeable",
        "godspeed",
        "perceived_intelligence",
        "Ignorant",
        "Knowledgeable",
    ),
    pair(
        "godspeed.intelligence.responsible",
        "godspeed",
        "perceived_intelligence",
        "Irresponsible",
        "Responsible",
    ),
    pair(
        "godspeed.intelligence.intelligent",
        "godspeed",
        "perceived_intelligence",
        "Unintelligent",
        "Intelligent",
    ),
    pair(
        "godspeed.intelligence.sensible",
        "godspeed",
        "perceived_intelligence",
        "Foolish",
        "Sensible",
    ),
    pair(
        "godspeed.safety.relaxed",
        "godspeed",
        "perceived_safety",
        "Anxious",
        "Relaxed",
    ),
    pair(
        "godspeed.safety.calm",
        "godspeed",
        "perceived_safety",
        "Agitated",
        "Calm",
    ),
    pair(
        "godspeed.safety.surprised",
        "godspeed",
        "perceived_safety",
        "Quiescent",
        "Surprised",
    ),
    capacity(
        "mind_perception.experience.fear",
        "experience",
        "NICO can feel afraid or fearful.",
    ),
    capacity(
        "mind_perception.agency.self_control",
        "agency",
        "NICO can exercise self-restraint over its desires and impulses.",
    ),
    capacity(
        "mind_perception.experience.pleasure",
        "experience",
        "NICO can feel pleasure or enjoyment.",
    ),
    capacity(
        "mind_perception.agency.memory",
        "agency",
        "NICO can remember you and what happened.",
    ),
    capacity(
        "mind_perception.experience.hunger",
        "experience",
        "NICO can feel hungry.",
    ),
    capacity(
        "mind_perception.agency.morality",
        "agency",
        "NICO can tell right from wrong and try to do right.",
    ),
    pair(
        "asch.generous",
        "asch",
        "generous",
        "Ungenerous",
        "Generous",
    ),
    pair("asch.wise", "asch", "wise", "Shrewd", "Wise"),
    pair("asch.happy", "asch", "happy", "Unhappy", "Happy"),
    pair(
        "asch.good_natured",
        "asch",
        "good_natured",
        "Irritable",
        "Good-natured",
    ),
    pair(
        "asch.sociable",
        "asch",
        "sociable",
        "Unsociable",
        "Sociable",
    ),
    pair(
        "asch.reliable",
        "asch",
        "reliable",
        "Unreliable",
        "Reliable",
    ),
    pair("asch.humane", "asch", "humane", "Ruthless", "Humane"),
    pair(
        "asch.persistent",
        "asch",
        "persistent",
        "Unstable",
        "Persistent",
    ),
    pair(
        "asch.altruistic",
        "asch",
        "altruistic",
        "Self-centred",
        "Altruistic",
    ),
    pair("asch.honest", "asch", "honest", "Dishonest", "Honest"),
];

/// The questionnaires' titles and instructions, as the page heads them.
pub const PARTS: &[(&str, &str, &str)] = &[
    (
        "godspeed",
        "Your impression of NICO",
        "Please rate your impression of NICO in the negotiation you just played on \
         these scales.",
    ),
    (
        "mind_perception",
        "NICO's mind",
        "How much do you agree with each statement about NICO?",
    ),
    (
        "asch",
        "NICO's personality",
        "Which word describes NICO better, as you saw it in this negotiation?",
    ),
];

/// A participant's ratings after one sub-condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ratings {
    /// 1 or 2: after which negotiation.
    pub order: usize,
    /// The robot of that negotiation.
    pub condition: StudyCondition,
    /// Every item's rating, 1 to [`SCALE`], by key.
    pub ratings: BTreeMap<String, u8>,
}

/// Why a filled-in questionnaire was refused.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RatingsError {
    /// A key that is not an item.
    #[error("`{key}` is not an item of the questionnaires")]
    Unknown {
        /// The key.
        key: String,
    },
    /// A rating off the scale.
    #[error("item `{key}` = {value}: must be 1 to {SCALE}")]
    OffScale {
        /// The item.
        key: String,
        /// The rating.
        value: i64,
    },
    /// An item left out.
    #[error("item `{key}` is not rated")]
    Missing {
        /// The item.
        key: String,
    },
}

/// Checks a filled-in questionnaire: every item rated once, 1 to
/// [`SCALE`], nothing else.
pub fn check(answers: &BTreeMap<String, i64>) -> Result<BTreeMap<String, u8>, RatingsError> {
    let mut ratings = BTreeMap::new();
    for (key, &value) in answers {
        if !ITEMS.iter().any(|i| i.key == key) {
            return Err(RatingsError::Unknown { key: key.clone() });
        }
        let rating = u8::try_from(value)
            .ok()
            .filter(|r| (1..=SCALE).contains(r))
            .ok_or_else(|| RatingsError::OffScale {
                key: key.clone(),
                value,
            })?;
        ratings.insert(key.clone(), rating);
    }
    if let Some(item) = ITEMS.iter().find(|i| !ratings.contains_key(i.key)) {
        return Err(RatingsError::Missing {
            key: item.key.to_owned(),
        });
    }
    Ok(ratings)
}

/// One row of the questionnaires' analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ItemTest {
    /// The item's key (or `questionnaire.dimension` for a dimension's mean).
    pub key: String,
    /// Ratings of the Patient High-arousal robot.
    pub n_patient_high_arousal: usize,
    /// Ratings of the Impatient Low-arousal robot.
    pub n_impatient_low_arousal: usize,
    /// Mean rating of each.
    pub mean_patient_high_arousal: Option<f64>,
    /// Mean rating of each.
    pub mean_impatient_low_arousal: Option<f64>,
    /// One-sided Mann-Whitney U of the Impatient Low-arousal ratings
    /// against the Patient High-arousal ones (alternative: higher), and
    /// its p (`None` with fewer than one rating on a side).
    pub u: Option<f64>,
    /// Its p-value.
    pub p: Option<f64>,
    /// Two-sided p of the two groups' baseline ratings (the paper's check
    /// that the baselines were rated alike).
    pub baseline_p: Option<f64>,
}

/// The ratings of `key` (an item, or a dimension's mean over its items)
/// by every participant of `condition` (and, for the baseline, of `group`'s
/// participants only).
fn ratings_of<'a>(
    sheets: impl Iterator<Item = (&'a Ratings, crate::experiments::study::Group)>,
    condition: StudyCondition,
    group: Option<crate::experiments::study::Group>,
    items: &[&str],
) -> Vec<f64> {
    sheets
        .filter(|(r, g)| r.condition == condition && group.is_none_or(|want| want == *g))
        .filter_map(|(r, _)| {
            let values: Vec<f64> = items
                .iter()
                .filter_map(|k| r.ratings.get(*k).map(|&v| f64::from(v)))
                .collect();
            (values.len() == items.len() && !values.is_empty())
                .then(|| values.iter().sum::<f64>() / values.len() as f64)
        })
        .collect()
}

/// The analysis of every item and every dimension over `sheets` (each with
/// its participant's group).
pub fn analyse(sheets: &[(Ratings, crate::experiments::study::Group)]) -> Vec<ItemTest> {
    use crate::experiments::study::Group;
    let mut rows: Vec<(String, Vec<&str>)> = ITEMS
        .iter()
        .map(|i| (i.key.to_owned(), vec![i.key]))
        .collect();
    let mut dimensions: Vec<(String, Vec<&str>)> = Vec::new();
    for item in ITEMS.iter().filter(|i| i.questionnaire != "asch") {
        let key = format!("{}.{}", item.questionnaire, item.dimension);
        match dimensions.iter_mut().find(|(k, _)| *k == key) {
            Some((_, items)) => items.push(item.key),
            None => dimensions.push((key, vec![item.key])),
        }
    }
    rows.extend(dimensions);
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    rows.into_iter()
        .map(|(key, items)| {
            let all = || sheets.iter().map(|(r, g)| (r, *g));
            let ph = ratings_of(all(), StudyCondition::PatientHighArousal, None, &items);
            let il = ratings_of(all(), StudyCondition::ImpatientLowArousal, None, &items);
            let test = mann_whitney_u(&il, &ph, Alternative::Greater, Method::Auto).ok();
            let base = |g| ratings_of(all(), StudyCondition::Baseline, Some(g), &items);
            let baseline_p = mann_whitney_u(
                &base(Group::ImpatientLowArousal),
                &base(Group::PatientHighArousal),
                Alternative::TwoSided,
                Method::Auto,
            )
            .ok()
            .map(|t| t.p);
            ItemTest {
                key,
                n_patient_high_arousal: ph.len(),
                n_impatient_low_arousal: il.len(),
                mean_patient_high_arousal: mean(&ph),
                mean_impatient_low_arousal: mean(&il),
                u: test.map(|t| t.u),
                p: test.map(|t| t.p),
                baseline_p,
            }
        })
        .collect()
}

/// The analysis as a report section.
pub fn report_section(rows: &[ItemTest]) -> String {
    let mut md = String::from(
        "\n## Questionnaires\n\nOne-sided Mann-Whitney U of the ratings of the Impatient \
         Low-arousal robot against the Patient High-arousal one (alternative: Impatient \
         Low-arousal rated higher), per item and per dimension (a participant's mean over \
         the dimension's items), as the paper; and the two-sided p of the two groups' \
         baseline ratings, which the paper checks before comparing the personalities. \
         Exact p without ties in small samples, the tie-corrected normal approximation \
         otherwise.\n\n\
         | item | n PH | n IL | mean PH | mean IL | U | p | baselines p |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    let num = |v: Option<f64>, d: usize| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.d$}"));
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            r.key,
            r.n_patient_high_arousal,
            r.n_impatient_low_arousal,
            num(r.mean_patient_high_arousal, 2),
            num(r.mean_impatient_low_arousal, 2),
            num(r.u, 1),
            num(r.p, 3),
            num(r.baseline_p, 3),
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::study::Group;

    fn all(rating: i64) -> BTreeMap<String, i64> {
        ITEMS.iter().map(|i| (i.key.to_owned(), rating)).collect()
    }

    #[test]
    fn the_items_are_the_papers_and_unique() {
        assert_eq!(ITEMS.len(), 24 + 6 + 10);
        let mut keys: Vec<&str> = ITEMS.iter().map(|i| i.key).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), ITEMS.len());
        let count = |q| ITEMS.iter().filter(|i| i.questionnaire == q).count();
        assert_eq!(
            (count("godspeed"), count("mind_perception"), count("asch")),
            (24, 6, 10)
        );
        // The dimensions the paper reports.
        for d in [
            "generous",
            "wise",
            "persistent",
            "altruistic",
            "good_natured",
        ] {
            assert!(ITEMS.iter().any(|i| i.dimension == d), "{d}");
        }
        for (q, _, _) in PARTS {
            assert!(count(q) > 0);
        }
    }

    #[test]
    fn a_questionnaire_is_checked_item_by_item() {
        assert_eq!(check(&all(3)).map(|r| r.len()), Ok(ITEMS.len()));
        let mut off = all(3);
        off.insert("asch.honest".into(), 6);
        assert_eq!(
            check(&off),
            Err(RatingsError::OffScale {
                key: "asch.honest".into(),
                value: 6
            })
        );
        off.insert("asch.honest".into(), -1);
        assert!(matches!(check(&off), Err(RatingsError::OffScale { .. })));
        let mut missing = all(3);
        missing.remove("godspeed.safety.calm");
        assert_eq!(
            check(&missing),
            Err(RatingsError::Missing {
                key: "godspeed.safety.calm".into()
            })
        );
        let mut extra = all(3);
        extra.insert("asch.tall".into(), 3);
        assert!(matches!(check(&extra), Err(RatingsError::Unknown { .. })));
    }

    #[test]
    fn the_analysis_tests_the_personalities_and_the_baselines() {
        let sheet = |condition, rating: u8| Ratings {
            order: 1,
            condition,
            ratings: ITEMS.iter().map(|i| (i.key.to_owned(), rating)).collect(),
        };
        let mut sheets = Vec::new();
        for (r, b) in [(1, 2), (2, 3), (2, 3), (3, 4)] {
            sheets.push((
                sheet(StudyCondition::PatientHighArousal, r),
                Group::PatientHighArousal,
            ));
            sheets.push((
                sheet(StudyCondition::Baseline, b),
                Group::PatientHighArousal,
            ));
        }
        for (r, b) in [(4, 2), (4, 3), (5, 4)] {
            sheets.push((
                sheet(StudyCondition::ImpatientLowArousal, r),
                Group::ImpatientLowArousal,
            ));
            sheets.push((
                sheet(StudyCondition::Baseline, b),
                Group::ImpatientLowArousal,
            ));
        }
        let rows = analyse(&sheets);
        let generous = rows.iter().find(|r| r.key == "asch.generous").expect("row");
        assert_eq!(
            (
                generous.n_patient_high_arousal,
                generous.n_impatient_low_arousal
            ),
            (4, 3)
        );
        // Every IL rating above every PH one: U = 12, the largest.
        assert_eq!(generous.u, Some(12.0));
        assert!(generous.p.is_some_and(|p| p < 0.05), "{generous:?}");
        assert_eq!(generous.mean_patient_high_arousal, Some(2.0));
        // Baselines rated alike: nothing tells them apart.
        assert!(generous.baseline_p.is_some_and(|p| p > 0.5), "{generous:?}");
        // The dimensions' means are rows too.
        assert!(rows.iter().any(|r| r.key == "godspeed.likeability"));
        assert!(rows.iter().any(|r| r.key == "mind_perception.agency"));
        assert!(report_section(&rows).contains("| asch.generous | 4 | 3 |"));
        // Nothing rated: rows without tests, no panic.
        assert!(analyse(&[]).iter().all(|r| r.p.is_none()));
    }
}
