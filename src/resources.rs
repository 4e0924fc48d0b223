//! What a run will ask of the machine, estimated before anything runs, so
//! that `check` and `run` refuse a size the machine cannot hold with the
//! number in the message, instead of aborting on a failed allocation later.

use std::path::{Path, PathBuf};

use crate::error::SettingError;

/// The environment variable that caps the memory a run may plan for (for
/// a job given less than the machine has, such as a Slurm job's `--mem`):
/// bytes, or with a binary unit as Slurm writes it (`512M`, `16G`, `1.5T`;
/// `K`, `M`, `G`, `T`, with or without `iB`).
pub const MEMORY_LIMIT_VAR: &str = "AFFCORE_MEMORY_LIMIT";

/// A size in bytes: a number, or one with a binary unit (`16G` is 16 GiB,
/// `512M`, `64k`, `1.5T`, `16GiB`; `B` alone is bytes). `None` if it is
/// not one, or past `u64`.
pub fn parse_bytes(text: &str) -> Option<u64> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let unit = unit.trim();
    let unit = unit
        .strip_suffix("iB")
        .or_else(|| unit.strip_suffix('B'))
        .unwrap_or(unit);
    let scale: u64 = match unit.to_ascii_uppercase().as_str() {
        "" => 1,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return None,
    };
    let bytes = if number.contains('.') {
        let value: f64 = number.parse().ok()?;
        let bytes = (value * scale as f64).round();
        (bytes.is_finite() && bytes < u64::MAX as f64).then_some(bytes as u64)?
    } else {
        number.parse::<u64>().ok()?.checked_mul(scale)?
    };
    Some(bytes)
}

/// The cap `AFFCORE_MEMORY_LIMIT` sets, if it is set; a value that is not
/// a size is refused with the variable and the value.
pub fn memory_limit_setting() -> Result<Option<u64>, SettingError> {
    let Some(value) = std::env::var_os(MEMORY_LIMIT_VAR) else {
        return Ok(None);
    };
    match value.to_str().and_then(parse_bytes) {
        Some(bytes) => Ok(Some(bytes)),
        None => Err(SettingError::invalid(
            MEMORY_LIMIT_VAR,
            format!("{MEMORY_LIMIT_VAR} = {value:?}: not a size (bytes, or 512M, 16G, 1.5T)"),
        )),
    }
}

/// What bounds the memory a run may still allocate, each where the
/// process has it: the machine's available memory, the address-space
/// limit (`ulimit -v`), the cgroup's limit (a container's, a Slurm job's)
/// and `AFFCORE_MEMORY_LIMIT`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryBounds {
    /// `MemAvailable` of `/proc/meminfo`.
    pub machine: Option<u64>,
    /// RLIMIT_AS less the address space the process already maps.
    pub address_space: Option<u64>,
    /// The tightest `memory.max` (cgroup v2) or `memory.limit_in_bytes`
    /// (v1) of the process's cgroup and its parents, less what the cgroup
    /// already uses.
    pub cgroup: Option<u64>,
    /// `AFFCORE_MEMORY_LIMIT`.
    pub setting: Option<u64>,
}

impl MemoryBounds {
    /// The bounds this process has now; a malformed
    /// `AFFCORE_MEMORY_LIMIT` is refused.
    pub fn of_process() -> Result<MemoryBounds, SettingError> {
        Ok(MemoryBounds::measured(memory_limit_setting()?))
    }

    /// The machine's, the address space's and the cgroup's bounds, with
    /// `setting` as `AFFCORE_MEMORY_LIMIT`'s.
    fn measured(setting: Option<u64>) -> MemoryBounds {
        MemoryBounds {
            machine: machine_available(),
            address_space: address_space_left(),
            cgroup: cgroup_left(),
            setting,
        }
    }

    /// The smallest bound with how a message says it (`this machine has {}
    /// available`), or `None` where none is known.
    fn smallest_named(&self) -> Option<(u64, &'static str)> {
        [
            (self.machine, "this machine has {} available"),
            (
                self.address_space,
                "the address-space limit (ulimit -v) leaves {}",
            ),
            (self.cgroup, "the cgroup's memory limit leaves {}"),
            (self.setting, "AFFCORE_MEMORY_LIMIT allows {}"),
        ]
        .into_iter()
        .filter_map(|(v, text)| v.map(|v| (v, text)))
        .min_by_key(|(v, _)| *v)
    }

    /// The smallest bound, or `None` where none is known.
    pub fn smallest(&self) -> Option<u64> {
        self.smallest_named().map(|(bytes, _)| bytes)
    }

    /// The smallest bound as a message says it (`this machine has 1.5 GiB
    /// available`, `the address-space limit (ulimit -v) leaves 1.0 GiB`);
    /// where none is known, the 2^48 bytes a check assumes.
    pub fn smallest_text(&self) -> String {
        let (bytes, text) = self
            .smallest_named()
            .unwrap_or((1 << 48, "this machine has {} available"));
        text.replace("{}", &bytes_text(u128::from(bytes)))
    }
}

/// Memory the run can still have: the smallest of [`MemoryBounds`], or
/// `None` where none is known. A malformed `AFFCORE_MEMORY_LIMIT` counts
/// as unset here (the other bounds still hold); the checks of a scenario
/// refuse it.
pub fn available_memory() -> Option<u64> {
    MemoryBounds::measured(memory_limit_setting().ok().flatten()).smallest()
}

fn machine_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    Some(status_kib(&text, "MemAvailable:")?.saturating_mul(1024))
}

/// RLIMIT_AS less the process's mapped address space (`VmSize`).
fn address_space_left() -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit into the struct it is given.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } != 0
        || limit.rlim_cur == libc::RLIM_INFINITY
    {
        return None;
    }
    let mapped = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| status_kib(&s, "VmSize:"))
        .unwrap_or(0);
    Some(limit.rlim_cur.saturating_sub(mapped.saturating_mul(1024)))
}

/// The kibibytes of the `key` line of a `/proc` file (`VmSize:`,
/// `MemAvailable:`).
fn status_kib(status: &str, key: &str) -> Option<u64> {
    status
        .lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// The room the process's cgroups leave: for each of its cgroup and the
/// cgroup's parents, the limit less the usage, the smallest of them.
fn cgroup_left() -> Option<u64> {
    let membership = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    cgroup_room(&membership, Path::new("/sys/fs/cgroup"))
}

/// The room of the cgroups named in `membership` (`/proc/self/cgroup`'s
/// text) under the cgroup file system at `root`.
fn cgroup_room(membership: &str, root: &Path) -> Option<u64> {
    let read = |p: PathBuf| std::fs::read_to_string(p).ok();
    let number = |t: Option<String>| t.and_then(|t| t.trim().parse::<u64>().ok());
    let mut room: Option<u64> = None;
    for line in membership.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let (base, limit_file, usage_file) = if controllers.is_empty() {
            // cgroup v2: at the root of the cgroup file system, or beside
            // v1's controllers (the hybrid layout).
            let unified = if root.join("cgroup.controllers").is_file() {
                root.to_owned()
            } else {
                root.join("unified")
            };
            (unified, "memory.max", "memory.current")
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                root.join("memory"),
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            )
        } else {
            continue;
        };
        let mut dir = base.join(path.trim_start_matches('/'));
        loop {
            // "max" (v2) is no limit; v1 writes a number near 2^63 for none.
            if let Some(limit) = number(read(dir.join(limit_file))).filter(|&l| l < 1 << 62) {
                let used = number(read(dir.join(usage_file))).unwrap_or(0);
                let left = limit.saturating_sub(used);
                room = Some(room.map_or(left, |r| r.min(left)));
            }
            if dir == base || !dir.pop() || !dir.starts_with(&base) {
                break;
            }
        }
    }
    room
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
    let bounds = MemoryBounds::of_process()?;
    let available = bounds.smallest().map_or(1u128 << 48, u128::from);
    if needed > available {
        return Err(SettingError::TooLarge {
            field: field.to_owned(),
            message: format!(
                "field `{field}` = {value}: needs about {} of memory; {}",
                bytes_text(needed),
                bounds.smallest_text()
            ),
        });
    }
    Ok(())
}

/// The most multiply-adds a run's nearest-neuron searches may take:
/// 10^16, about 28 hours at 10^11 a second (a fast GPU's pace; a machine
/// without one is slower). A size past it would run for days, and is
/// refused by `check` rather than left to run.
pub const MAX_MULTIPLY_ADDS: u128 = 10_000_000_000_000_000;

/// Refuses `field` = `value` when the work it asks for, `multiply_adds`,
/// exceeds [`MAX_MULTIPLY_ADDS`].
pub(crate) fn check_work(
    field: &str,
    value: u128,
    multiply_adds: u128,
) -> Result<(), SettingError> {
    if multiply_adds > MAX_MULTIPLY_ADDS {
        return Err(SettingError::TooLarge {
            field: field.to_owned(),
            message: format!(
                "field `{field}` = {value}: needs about {multiply_adds:.1e} multiply-adds; a run \
                 may take at most 1e16 (about 28 hours at 1e11 a second, a fast GPU's pace)"
            ),
        });
    }
    Ok(())
}

/// [`check_memory`] of `bytes_each` bytes for each combination of several
/// sizes (their product), naming the largest size's field.
pub(crate) fn check_memory_of_product(
    sizes: &[(&str, usize)],
    bytes_each: u128,
) -> Result<(), SettingError> {
    let (field, value) = sizes
        .iter()
        .copied()
        .max_by_key(|&(_, v)| v)
        .unwrap_or(("", 0));
    let count = product(&sizes.iter().map(|&(_, v)| v).collect::<Vec<_>>());
    check_memory(field, value as u128, count, bytes_each)
}

/// The product of `sizes`, saturating.
pub(crate) fn product(sizes: &[usize]) -> u128 {
    sizes
        .iter()
        .fold(1u128, |p, &v| p.saturating_mul(v as u128))
}

/// A file read whole and parsed takes up to about this many times its
/// size in memory (its bytes, and what they are parsed into).
pub const FILE_FACTOR: u64 = 3;

/// Reads `path` whole, refusing (before anything is allocated for it) a
/// file the process could not hold [`FILE_FACTOR`] times over: an
/// `InvalidData` error that says its size and the bound that refuses it.
/// A device or a pipe (whose size says nothing: `/dev/zero` never ends) is
/// read up to that bound and refused past it.
pub fn read_whole(path: &Path) -> std::io::Result<Vec<u8>> {
    let len = std::fs::metadata(path)?.len();
    let bounds = MemoryBounds::measured(memory_limit_setting().ok().flatten());
    let too_large = |len: u128, more: &str| {
        let needed = len * u128::from(FILE_FACTOR);
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the file is {more}{}: reading it takes about {}, and {}",
                bytes_text(len),
                bytes_text(needed),
                bounds.smallest_text()
            ),
        )
    };
    let limit = bounds.smallest().map(|b| b / FILE_FACTOR);
    if let Some(limit) = limit
        && len > limit
    {
        return Err(too_large(u128::from(len), ""));
    }
    let bytes = read_at_most(path, limit.unwrap_or(u64::MAX))?;
    match bytes {
        Ok(bytes) => Ok(bytes),
        Err(read) => Err(too_large(u128::from(read), "more than ")),
    }
}

/// Reads `path` whole if it holds at most `limit` bytes (`Ok(Ok)`), else
/// stops after `limit + 1` (`Ok(Err(bytes read))`): a file that grew, a
/// device or a pipe never makes it read more.
pub fn read_at_most(path: &Path, limit: u64) -> std::io::Result<Result<Vec<u8>, u64>> {
    use std::io::Read as _;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    let read = bytes.len() as u64;
    Ok(if read > limit { Err(read) } else { Ok(bytes) })
}

/// [`read_whole`] as UTF-8 text.
pub fn read_whole_string(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_whole(path)?)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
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

/// Sizes with units; the room a cgroup and its parents leave, v2 and v1,
/// on a made-up cgroup file system; the smallest bound named.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_slurm_writes_them() {
        assert_eq!(parse_bytes("1024"), Some(1024));
        assert_eq!(parse_bytes("64k"), Some(64 << 10));
        assert_eq!(parse_bytes("512M"), Some(512 << 20));
        assert_eq!(parse_bytes(" 16G "), Some(16 << 30));
        assert_eq!(parse_bytes("16GiB"), Some(16 << 30));
        assert_eq!(parse_bytes("16GB"), Some(16 << 30));
        assert_eq!(parse_bytes("1.5T"), Some(3 << 39));
        assert_eq!(parse_bytes("100B"), Some(100));
        for bad in [
            "",
            "G",
            "16X",
            "-1G",
            "1e9",
            "16 G B",
            "99999999999999999999",
            "9999999999T",
        ] {
            assert_eq!(parse_bytes(bad), None, "{bad}");
        }
    }

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().expect("a folder")).expect("folder");
        std::fs::write(path, text).expect("writes");
    }

    #[test]
    fn a_cgroup_leaves_its_tightest_limit_less_its_usage() {
        let root = std::env::temp_dir().join(format!("affcore-cgroup-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        // v2: the job's cgroup is unlimited, its parent allows 4 GiB and
        // uses 1 GiB.
        write(&root.join("v2/cgroup.controllers"), "memory\n");
        write(
            &root.join("v2/slurm/memory.max"),
            &format!("{}\n", 4u64 << 30),
        );
        write(
            &root.join("v2/slurm/memory.current"),
            &format!("{}\n", 1u64 << 30),
        );
        write(&root.join("v2/slurm/job_7/memory.max"), "max\n");
        write(&root.join("v2/slurm/job_7/memory.current"), "4096\n");
        assert_eq!(
            cgroup_room("0::/slurm/job_7\n", &root.join("v2")),
            Some(3 << 30)
        );
        // v1 in the hybrid layout: the memory controller's own tree, a
        // limit of 2 GiB with 512 MiB used; no limit is 2^63 less a page.
        write(
            &root.join("v1/memory/docker/c1/memory.limit_in_bytes"),
            &format!("{}", 2u64 << 30),
        );
        write(
            &root.join("v1/memory/docker/c1/memory.usage_in_bytes"),
            &format!("{}", 512u64 << 20),
        );
        write(
            &root.join("v1/memory/memory.limit_in_bytes"),
            "9223372036854771712",
        );
        let membership = "4:memory:/docker/c1\n3:cpu,cpuacct:/docker/c1\n0::/\n";
        assert_eq!(cgroup_room(membership, &root.join("v1")), Some(3 << 29));
        // Unlimited everywhere, or no cgroup file system: no bound.
        assert_eq!(cgroup_room("4:memory:/\n", &root.join("v1")), None);
        assert_eq!(cgroup_room("0::/x\n", &root.join("none")), None);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn the_smallest_bound_is_the_one_a_refusal_names() {
        let bounds = MemoryBounds {
            machine: Some(8 << 30),
            address_space: Some(2 << 30),
            cgroup: Some(4 << 30),
            setting: None,
        };
        assert_eq!(bounds.smallest(), Some(2 << 30));
        assert_eq!(
            bounds.smallest_text(),
            "the address-space limit (ulimit -v) leaves 2.0 GiB"
        );
        let set = MemoryBounds {
            setting: Some(1 << 30),
            ..bounds
        };
        assert_eq!(set.smallest_text(), "AFFCORE_MEMORY_LIMIT allows 1.0 GiB");
        assert_eq!(
            MemoryBounds::default().smallest_text(),
            "this machine has 256.0 TiB available"
        );
    }
}
