//! Memory checks before allocations sized by user input: how much a process may still take,
//! and a readable size.
//!
//! A batch of a billion envs must be refused with a message, not abort the process when the
//! allocation fails (or get it killed by the kernel's OOM killer after the allocation
//! succeeded on overcommitted memory and the pages are touched). So the batch estimates what
//! it needs and compares it with what is available before allocating anything.

/// Bytes this process may still allocate: the kernel's `MemAvailable`, lowered to the room
/// left under the memory limit of the process's cgroup (containers, CI runners) and under its
/// address-space limit (`ulimit -v`, common on clusters) when there are such limits. `None`
/// where none is known (not Linux): then only the allocator's own failure is caught.
pub fn available_memory() -> Option<u64> {
    let kb_field = |file: &str, key: &str| {
        std::fs::read_to_string(file).ok().and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix(key))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
                .map(|kb| kb * 1024)
        })
    };
    let meminfo = kb_field("/proc/meminfo", "MemAvailable:");
    let address_space = address_space_limit()
        .and_then(|limit| kb_field("/proc/self/status", "VmSize:").map(|used| limit.saturating_sub(used)));
    [meminfo, cgroup_room(), address_space].into_iter().flatten().min()
}

/// The process's address-space limit (`RLIMIT_AS`) in bytes, if it has one.
fn address_space_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    line.trim_start_matches("Max address space").split_whitespace().next()?.parse().ok()
}

/// The room left under the cgroup's memory limit (v2 `memory.max`, or v1
/// `memory.limit_in_bytes`), if the process has a finite one.
fn cgroup_room() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok().and_then(|s| s.trim().parse::<u64>().ok());
    let own = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|s| s.lines().find_map(|l| l.strip_prefix("0::").map(|p| p.trim().to_string())));
    let mut dirs = Vec::new();
    if let Some(p) = own.filter(|p| p != "/") {
        dirs.push(format!("/sys/fs/cgroup{p}"));
    }
    dirs.push("/sys/fs/cgroup".to_string());
    for d in &dirs {
        if let (Some(max), Some(current)) = (read(&format!("{d}/memory.max")), read(&format!("{d}/memory.current"))) {
            return Some(max.saturating_sub(current));
        }
    }
    let (limit, usage) =
        (read("/sys/fs/cgroup/memory/memory.limit_in_bytes"), read("/sys/fs/cgroup/memory/memory.usage_in_bytes"));
    // v1 reports "no limit" as a huge number (close to 2^63).
    match (limit, usage) {
        (Some(l), Some(u)) if l < 1 << 60 => Some(l.saturating_sub(u)),
        _ => None,
    }
}

/// A byte count for people: `512 B`, `3.2 kB`, `45.6 MB`, `456.0 GB`.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "kB", "MB", "GB", "TB", "PB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 { format!("{bytes} B") } else { format!("{v:.1} {}", UNITS[u]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_well() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3_200), "3.2 kB");
        assert_eq!(human_bytes(456_000_000_000), "456.0 GB");
    }

    #[test]
    fn this_linux_machine_reports_its_available_memory() {
        if cfg!(target_os = "linux") {
            let a = available_memory().expect("MemAvailable is in /proc/meminfo on Linux");
            assert!(a > 1 << 20, "{a}");
        }
    }
}
