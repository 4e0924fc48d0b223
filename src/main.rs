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
    // A panic is an internal fault: the hook has printed it; the status
    // says so (70) rather than Rust's 101.
    match std::panic::catch_unwind(cli::main) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        // The reader of standard output has gone (`| head`): nothing is lost.
        Ok(Err(e))
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            ExitCode::SUCCESS
        }
        Ok(Err(e)) => {
            eprintln!("error: {}", cli::exit::message(&e));
            ExitCode::from(cli::exit::code(&e))
        }
        Err(_) => {
            eprintln!("error: internal error (the panic above); please report it");
            ExitCode::from(cli::exit::SOFTWARE)
        }
    }
}
