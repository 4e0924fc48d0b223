//! What a run will ask of the machine, estimated before anything runs, so
//! that `check` and `run` refuse a size the machine cannot hold with the
//! number in the message, instead of aborting on a failed allocation later.

use crate::error::SettingError;

/// The environment variable that caps the memory a run may plan for, in
/// bytes (for a job given less than the machine has, such as a Slurm job's
/// `--mem`).
pub const MEMORY_LIMIT_VAR: &str = "AFFCORE_MEMORY_LIMIT";

/// Memory the machine can give a run now (`MemAvailable` of
/// `/proc/meminfo`, capped by `AFFCORE_MEMORY_LIMIT` bytes when set), or
/// `None` where neither says.
pub fn available_memory() -> Option<u64> {
    let limit = std::env::var(MEMORY_LIMIT_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok());
    let machine = (|| {
        let text = std::fs::read_to_string("/proc/meminfo").ok()?;
        let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib.saturating_mul(1024))
    })();
    match (machine, limit) {
        (Some(m), Some(l)) => Some(m.min(l)),
        (m, l) => m.or(l),
    }
}

/// A byte count as a person reads it (1.5 GiB).
pub fn bytes_text(bytes: u128) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Refuses `field` = `value` when the memory it needs, `count` items of
/// `bytes_each` bytes, exceeds what the machine has available (or, where
/// the machine does not say, 2^48 bytes, far past any machine's memory).
pub(crate) fn check_memory(
    field: &str,
    value: u128,
    count: u128,
    bytes_each: u128,
) -> Result<(), SettingError> {
    let needed = count.saturating_mul(bytes_each);
    let available = available_memory().map_or(1u128 << 48, u128::from);
    if needed > available {
        return Err(SettingError::TooLarge {
            field: field.to_owned(),
            message: format!(
                "field `{field}` = {value}: needs about {} of memory; this machine has {} available",
                bytes_text(needed),
                bytes_text(available)
            ),
        });
    }
    Ok(())
}

/// The most chunks an introduction round or a watch after a rejection may
/// last: 100,000 chunks of 500 ms are about 14 hours of interaction.
pub const MAX_PHASE_CHUNKS: usize = 100_000;

/// Refuses a phase of more than [`MAX_PHASE_CHUNKS`] chunks.
pub(crate) fn check_chunks(field: &str, chunks: usize) -> Result<(), SettingError> {
    if chunks > MAX_PHASE_CHUNKS {
        return Err(SettingError::TooLarge {
            field: field.to_owned(),
            message: format!(
                "field `{field}` = {chunks}: at most {MAX_PHASE_CHUNKS} chunks (about 14 hours \
                 of interaction at 500 ms a chunk)"
            ),
        });
    }
    Ok(())
}
