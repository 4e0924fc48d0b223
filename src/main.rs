//! The `affcore` command line: the scenario runner, the scenario checker,
//! shard merging, and the GWR and MCCNN tools; each command is a module of
//! `cli`.

use std::process::ExitCode;

/// Writes a line to standard output. A closed pipe (`affcore ... | head`)
/// comes back as an error that [`main`] ends on quietly.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?;
    }};
}

mod cli;

fn main() -> ExitCode {
    match cli::main() {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of standard output has gone (`| head`): nothing is lost.
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {}", message(&e));
            // A run stopped by a signal says which: 128 plus its number.
            let stopped = e.chain().find_map(|c| {
                c.downcast_ref::<affcore::stop::Stopped>()
                    .copied()
                    .or_else(|| {
                        c.downcast_ref::<affcore::engine::runner::RunError>()
                            .and_then(affcore::engine::runner::RunError::stopped)
                    })
            });
            match stopped {
                Some(stopped) => ExitCode::from(stopped.exit_code()),
                None => ExitCode::FAILURE,
            }
        }
    }
}

/// The error and its causes, each once: a cause whose text its error's
/// message already holds (an error that shows its source and also gives it
/// as its cause) is not repeated.
fn message(e: &anyhow::Error) -> String {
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
