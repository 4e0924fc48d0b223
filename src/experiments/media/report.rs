//! The media perception's report section.

use super::MediaResults;

/// The report's section on the MCCNN.
pub fn report_section(r: &MediaResults) -> String {
    let mut s = String::from("## Media perception (MCCNN)\n\n");
    s.push_str(&format!(
        "Clips from `{}` ({} train / {} validation / {} test, {} chunks of 500 ms); model `{}` \
         ({}, {} epochs, kept epoch {}).\n\n",
        r.data.display(),
        r.clips[0],
        r.clips[1],
        r.clips[2],
        r.chunks,
        r.model.display(),
        match r.train_seconds {
            Some(t) => format!("trained in this run in {t:.1} s"),
            None => "trained before".to_owned(),
        },
        r.epochs[0],
        r.epochs[1]
    ));
    s.push_str("| Held-out CCC | Arousal | Valence | Paper (real data) |\n|---|---|---|---|\n");
    for (name, sc, paper) in [
        ("Face and voice", &r.test[0], "0.75 / 0.53"),
        (
            "Face alone",
            &r.test[1],
            "0.68 / 0.57 (face channel, Aff-Wild + AFEW-VA)",
        ),
        ("Voice alone", &r.test[2], "-"),
    ] {
        s.push_str(&format!(
            "| {name} | {:.3} | {:.3} | {paper} |\n",
            sc.ccc_arousal, sc.ccc_valence
        ));
    }
    s.push('\n');
    s
}
