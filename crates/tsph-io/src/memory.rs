//! Resident memory of this process, from `/proc/self/status`, and the memory available to a
//! new allocation, from `/proc/meminfo` (Linux; `None` elsewhere).

/// Peak resident set size (`VmHWM`) in bytes.
pub fn peak_memory_bytes() -> Option<u64> {
    status_field("VmHWM")
}

/// Current resident set size (`VmRSS`) in bytes.
pub fn current_memory_bytes() -> Option<u64> {
    status_field("VmRSS")
}

/// Memory available for new allocations without swapping (`MemAvailable`), in bytes.
pub fn available_memory_bytes() -> Option<u64> {
    if !cfg!(target_os = "linux") {
        return None;
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_kb(&text, "MemAvailable")
}

fn status_field(key: &str) -> Option<u64> {
    if !cfg!(target_os = "linux") {
        return None;
    }
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_kb(&text, key)
}

/// The value of a `Key:   1234 kB` line, in bytes.
fn parse_kb(status: &str, key: &str) -> Option<u64> {
    status.lines().find_map(|line| {
        let rest = line.strip_prefix(key)?.strip_prefix(':')?;
        let mut it = rest.split_whitespace();
        let value: u64 = it.next()?.parse().ok()?;
        match it.next() {
            Some("kB") | None => Some(value * 1024),
            Some(_) => None,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_status_lines() {
        let s = "Name:\tx\nVmPeak:\t  9000 kB\nVmHWM:\t    1234 kB\nVmRSS:\t  1000 kB\n";
        assert_eq!(parse_kb(s, "VmHWM"), Some(1234 * 1024));
        assert_eq!(parse_kb(s, "VmRSS"), Some(1000 * 1024));
        assert_eq!(parse_kb(s, "VmSwap"), None);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn reads_own_process() {
        // Current first: the high-water mark read afterwards cannot be below it (reading the peak
        // first raced with the test threads' own allocations).
        let now = current_memory_bytes().unwrap();
        let peak = peak_memory_bytes().unwrap();
        assert!(now > 0 && peak >= now, "peak {peak} now {now}");
        let avail = available_memory_bytes().unwrap();
        assert!(avail > now / 100, "available {avail}");
    }
}
