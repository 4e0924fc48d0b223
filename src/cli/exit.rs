//! Exit statuses a script can tell apart, after BSD's `sysexits.h` (which
//! Python's `os.EX_*` and many Unix tools follow):
//!
//! | status | meaning |
//! |---|---|
//! | 0 | done |
//! | 2 | usage: an unknown option, a value an option's parser refuses (clap's own) |
//! | 65 | bad input (`EX_DATAERR`): a scenario, data, network, policy, shard or recording that is wrong, too large or does not fit the command |
//! | 74 | input or output failed (`EX_IOERR`): a file that is missing or cannot be read or written, a folder that cannot be made, a port in use |
//! | 70 | an internal fault (`EX_SOFTWARE`): a panic, or a state the engine should never reach; worth a report |
//! | 128 + n | stopped by signal n (130 SIGINT, 143 SIGTERM), at the next chunk |

/// A command line the program cannot use (clap exits with it itself).
#[allow(dead_code)]
pub const USAGE: u8 = 2;
/// Input that is wrong: `EX_DATAERR`.
pub const DATA: u8 = 65;
/// An internal fault: `EX_SOFTWARE`.
pub const SOFTWARE: u8 = 70;
/// Input or output that failed: `EX_IOERR`.
pub const IO: u8 = 74;

/// A state the engine should never reach: its error exits [`SOFTWARE`].
#[derive(Debug, thiserror::Error)]
#[error("internal error: {0} (please report it)")]
pub struct Internal(pub String);

/// Failures already reported one by one (`check` of several scenarios):
/// the command exits `status`, the worst of theirs.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Reported(pub String, pub u8);

/// The worse of two statuses: an internal fault over a failed input or
/// output over bad input (0: none yet).
pub fn worse(a: u8, b: u8) -> u8 {
    let rank = |s: u8| match s {
        0 => 0,
        DATA => 1,
        IO => 2,
        SOFTWARE => 3,
        _ => 4,
    };
    if rank(b) > rank(a) { b } else { a }
}

/// The error and its causes, each once: a cause whose text its error's
/// message already holds (an error that shows its source and also gives it
/// as its cause) is not repeated.
pub fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// The exit status of a command that failed with `e`: a signal's, else
/// [`SOFTWARE`] for an [`Internal`] error, [`IO`] where an operating
/// system's input or output error is among its causes (other than
/// `InvalidData`, which says the content is wrong), else [`DATA`]: what
/// the engine refuses is what it was given.
pub fn code(e: &anyhow::Error) -> u8 {
    let stopped = e.chain().find_map(|c| {
        c.downcast_ref::<affcore::stop::Stopped>()
            .copied()
            .or_else(|| {
                c.downcast_ref::<affcore::engine::runner::RunError>()
                    .and_then(affcore::engine::runner::RunError::stopped)
            })
    });
    if let Some(stopped) = stopped {
        return stopped.exit_code();
    }
    if let Some(Reported(_, status)) = e.downcast_ref::<Reported>() {
        return *status;
    }
    if e.chain().any(|c| c.downcast_ref::<Internal>().is_some()) {
        return SOFTWARE;
    }
    // The system's errors among the causes, and those that the engine's
    // errors hold without chaining them (they show them in their message,
    // as the Rust API guidelines ask of an error that does not chain).
    let io = e
        .chain()
        .filter_map(|c| {
            c.downcast_ref::<std::io::Error>()
                .or_else(|| {
                    c.downcast_ref::<affcore::engine::runner::RunError>()
                        .and_then(affcore::engine::runner::RunError::io_error)
                })
                .or_else(|| {
                    c.downcast_ref::<affcore::engine::scenario::PlanError>()
                        .and_then(affcore::engine::scenario::PlanError::io_error)
                })
                .or_else(|| match c.downcast_ref() {
                    Some(affcore::engine::scenario::ScenarioError::Io { error, .. }) => Some(error),
                    _ => None,
                })
                .or_else(|| match c.downcast_ref() {
                    Some(affcore::io::csv::CsvError::Io { error, .. }) => Some(error),
                    _ => None,
                })
        })
        .any(|io| io.kind() != std::io::ErrorKind::InvalidData);
    if io { IO } else { DATA }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_failure_has_its_status() {
        let data = anyhow::anyhow!("field `epochs` = 0: must be at least 1");
        assert_eq!(code(&data), DATA);
        let missing = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::NotFound))
            .context("scenarios/none.toml: cannot read scenario");
        assert_eq!(code(&missing), IO);
        let content = anyhow::Error::new(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        ))
        .context("bin.toml");
        assert_eq!(code(&content), DATA);
        let internal = anyhow::Error::new(Internal("training produced no network".into()))
            .context("network `patient`");
        assert_eq!(code(&internal), SOFTWARE);
        let stopped = anyhow::Error::new(affcore::stop::Stopped { signal: 15 });
        assert_eq!(code(&stopped), 143);
        // clap's own usage errors exit USAGE.
        let usage = crate::cli::definition()
            .try_get_matches_from(["affcore", "run", "--no-such-option"])
            .expect_err("refused");
        assert_eq!(usage.exit_code(), i32::from(USAGE));
    }
}
