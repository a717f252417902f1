//! `N` copies of one controller for a batch (one per robot), made without
//! aborting the process when they do not fit in memory: a copy's size
//! (its buffers included, which Rust allocates infallibly) is measured as
//! the growth of the process's resident memory while the first copies are
//! made, and before each further block the copies still to make are
//! weighed against the memory the process can still have (the system's,
//! its address-space limit, its control group's). Between blocks, Ctrl-C
//! is checked. Where the system does not tell (no `/proc`), only the
//! vector of copies itself is checked.

use std::time::{Duration, Instant};

use pyo3::prelude::*;

/// The largest share of the available memory one block of copies may take.
const BLOCK_SHARE: u64 = 4;

/// How long a block of copies takes between two checks for Ctrl-C.
const BLOCK_TIME: Duration = Duration::from_millis(50);

/// `rows` clones of `original`, or `MemoryError` when they would not fit.
pub(crate) fn clones<T: Clone + Send + Sync>(py: Python<'_>, original: &T, rows: usize) -> PyResult<Vec<T>> {
    let inline = std::mem::size_of::<T>().max(1) as u64;
    let mut out: Vec<T> = Vec::new();
    out.try_reserve_exact(rows).map_err(|_| too_big(rows, inline, None))?;
    let (mut grown, mut block) = (0u64, 1usize);
    while out.len() < rows {
        let made = out.len() as u64;
        // bytes per copy: what the copies made so far took, at least their inline part
        let each = grown.checked_div(made).unwrap_or(0).max(inline);
        let left = (rows - out.len()) as u64;
        if let Some(free) = available_bytes() {
            if left.saturating_mul(each) > free {
                return Err(too_big(rows, each, Some(free)));
            }
            block = block.min((free / BLOCK_SHARE / each).max(1) as usize);
        }
        let count = block.min(rows - out.len());
        let (before, began) = (resident_bytes(), Instant::now());
        py.detach(|| out.extend((0..count).map(|_| original.clone())));
        if let (Some(a), Some(b)) = (before, resident_bytes()) {
            grown = grown.saturating_add(b.saturating_sub(a));
        }
        py.check_signals()?;
        // blocks of about 50 ms between checks for Ctrl-C
        let took = began.elapsed();
        if took < BLOCK_TIME / 2 {
            block = block.saturating_mul(2);
        } else if took > BLOCK_TIME * 2 {
            block = (block / 2).max(1);
        }
    }
    Ok(out)
}

fn too_big(rows: usize, each: u64, free: Option<u64>) -> PyErr {
    let need = (rows as f64) * (each as f64) / 1e9;
    let free = free.map(|f| format!(", {:.2} GB are available", f as f64 / 1e9)).unwrap_or_default();
    pyo3::exceptions::PyMemoryError::new_err(format!(
        "a batch of {rows} robots keeps one copy of the controller per robot (about {each} bytes each, \
         {need:.2} GB in all){free}: step fewer robots per controller (one controller per group of rows)"
    ))
}

/// A `kB` field of a `/proc` file, in bytes.
fn proc_kb(path: &str, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line[field.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    kb.checked_mul(1024)
}

/// The memory this process can still have (Linux): the least of what the
/// system can give without swapping, what its address-space limit
/// (`RLIMIT_AS`) leaves, and what its control group's limit leaves.
fn available_bytes() -> Option<u64> {
    let system = proc_kb("/proc/meminfo", "MemAvailable:")?;
    let address_space =
        address_space_limit().and_then(|limit| Some(limit.saturating_sub(proc_kb("/proc/self/status", "VmSize:")?)));
    let group = read_u64("/sys/fs/cgroup/memory.max")
        .and_then(|max| Some(max.saturating_sub(read_u64("/sys/fs/cgroup/memory.current")?)));
    Some([address_space, group].into_iter().flatten().fold(system, u64::min))
}

/// The soft `RLIMIT_AS` in bytes, from `/proc/self/limits` (none when unlimited).
fn address_space_limit() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = text.lines().find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..].split_whitespace().next()?.parse().ok()
}

/// A file holding one number ("max" and the like: none).
fn read_u64(path: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// This process's resident memory (Linux).
fn resident_bytes() -> Option<u64> {
    proc_kb("/proc/self/status", "VmRSS:")
}
