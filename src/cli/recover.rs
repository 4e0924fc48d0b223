//! `affcore recover`: an interrupted recording as a complete one.

use std::path::PathBuf;

use affcore::io::recover::{default_output, recover};
use anyhow::Result;
use clap::Args;

/// `affcore recover`'s arguments.
#[derive(Args)]
pub struct RecoverArgs {
    /// The recording (an interrupted run's `*.mcap.partial`, or any MCAP
    /// file cut off or damaged at its end).
    pub file: PathBuf,
    /// Where to write the complete recording (default: the input without
    /// `.partial`, else `NAME.recovered.mcap`).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Replace the output if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Writes what the recording holds up to its last complete chunk as a
/// complete recording and says what was kept.
pub fn command(args: RecoverArgs) -> Result<()> {
    let out = args.out.unwrap_or_else(|| default_output(&args.file));
    let r = recover(&args.file, &out, args.force)?;
    let how = match (&r.stopped, r.complete) {
        (_, true) => "the input was complete".to_owned(),
        (Some(why), false) => {
            format!("kept up to the last complete chunk; reading stopped at: {why}")
        }
        (None, false) => "the input ended without its summary".to_owned(),
    };
    out!(
        "recovered {} messages on {} channels into {} ({how})",
        r.messages,
        r.channels,
        r.file.display()
    );
    Ok(())
}
