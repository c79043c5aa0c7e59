//! Memory budgets: every request is sized before anything is allocated, and refused with the
//! numbers when it does not fit.
//!
//! The host budget is half of the machine's physical memory (`MemTotal` in `/proc/meminfo`;
//! 4 GiB where that cannot be read), or the size given by `--memory-limit` / `TEXMAP_MEMORY_LIMIT`
//! (`8G`, `512M`, plain bytes). The device budget is the device's largest device-local heap. On a
//! CPU device (lavapipe) device memory is host memory, so both sides count against the host
//! budget together.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

static HOST_LIMIT: OnceLock<u64> = OnceLock::new();

/// Bytes of device memory held now by live buffers and images, every device of the process
/// together (the budget is the process's).
static DEVICE_LIVE: AtomicU64 = AtomicU64::new(0);

/// Host bytes assumed where `/proc/meminfo` cannot be read.
const FALLBACK_HOST_BYTES: u64 = 4 << 30;

/// A request that does not fit its budget.
#[derive(Debug, thiserror::Error)]
#[error(
    "{what} needs about {} of memory ({}), more than the {budget_name} of {}; \
     ask for less{hint}",
    mib(*need),
    detail,
    mib(*budget)
)]
pub struct OverBudget {
    /// What was asked for.
    pub what: String,
    /// Bytes it needs.
    pub need: u64,
    /// How the bytes split (host, device).
    pub detail: String,
    /// Bytes allowed.
    pub budget: u64,
    /// Which budget it exceeds.
    pub budget_name: &'static str,
    /// How to raise the budget, if it can be raised.
    pub hint: &'static str,
}

/// Bytes for messages: whole bytes below 1 KiB, then KiB, MiB, and GiB from 10 GiB on (so a
/// small budget never reads "0.0 MiB").
pub fn mib(bytes: u64) -> String {
    if bytes >= 10 << 30 {
        format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else if bytes >= 1 << 20 {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    } else if bytes >= 1 << 10 {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    } else if bytes == 1 {
        "1 byte".to_string()
    } else {
        format!("{bytes} bytes")
    }
}

/// Parses `8G`, `512M`, `64K` (binary multiples, fractions allowed: `1.5G`) or plain bytes
/// (a whole number). Refused, naming the value: anything that is not a number, a value that is
/// not positive, less than one byte (`0.1`, `1e-9K`), a fraction of a byte (`100.5`), or more
/// than a 64-bit byte count holds (`1e400G`).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('G') => (&t[..t.len() - 1], 1u64 << 30),
        Some('M') => (&t[..t.len() - 1], 1 << 20),
        Some('K') => (&t[..t.len() - 1], 1 << 10),
        _ => (t, 1),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a size (e.g. 8G, 512M, 64K, 1048576)"))?;
    if v.is_nan() {
        return Err(format!("{s:?} is not a size (e.g. 8G, 512M, 64K, 1048576)"));
    }
    if v < 0.0 || (v == 0.0 && v.is_sign_negative()) {
        return Err(format!("{s:?}: a memory limit must be positive"));
    }
    let bytes = v * mult as f64;
    // 2^64 is exact in f64; everything from it on (and infinity) overflows a u64.
    if bytes >= 18_446_744_073_709_551_616.0 {
        return Err(format!(
            "{s:?}: more bytes than a 64-bit count holds (at most about 16 EiB)"
        ));
    }
    if bytes < 1.0 {
        return Err(format!(
            "{s:?} is less than one byte; a memory limit is at least 1 byte (e.g. 512M, 8G)"
        ));
    }
    if mult == 1 && bytes.fract() != 0.0 {
        return Err(format!(
            "{s:?}: a fraction of a byte is not a size; give whole bytes or a K, M or G suffix"
        ));
    }
    // A suffixed fraction (`1.3G`) is rounded down to whole bytes.
    Ok(bytes as u64)
}

/// Sets the host budget for this process (the `--memory-limit` flag); the first call wins.
pub fn set_host_limit(bytes: u64) {
    let _ = HOST_LIMIT.set(bytes);
}

/// The host budget in bytes: the set limit, else `TEXMAP_MEMORY_LIMIT`, else half of physical
/// memory.
pub fn host_limit() -> u64 {
    *HOST_LIMIT.get_or_init(|| {
        if let Ok(s) = std::env::var("TEXMAP_MEMORY_LIMIT") {
            // The command line refuses a bad value (clap reads the variable through
            // `parse_size` too); a library caller is told and gets the default.
            match parse_size(&s) {
                Ok(v) => return v,
                Err(e) => log::warn!("TEXMAP_MEMORY_LIMIT ignored: {e}"),
            }
        }
        physical_memory().map_or(FALLBACK_HOST_BYTES, |m| m / 2)
    })
}

/// `MemTotal` from `/proc/meminfo`, in bytes.
pub fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// What one request needs, in bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Estimate {
    /// Host (CPU) memory.
    pub host: u64,
    /// Device memory.
    pub device: u64,
}

impl Estimate {
    /// `host` bytes on the host, none on the device.
    pub fn host(host: u64) -> Self {
        Self { host, device: 0 }
    }

    /// Both sides added.
    pub fn total(&self) -> u64 {
        self.host.saturating_add(self.device)
    }

    /// Checks the estimate against the host budget and, when `device` is given (the largest
    /// device-local heap and whether device memory is host memory), the device's.
    pub fn check(&self, what: &str, device: Option<(u64, bool)>) -> Result<(), OverBudget> {
        let mut detail = format!("host {}, device {}", mib(self.host), mib(self.device));
        let live = device_live();
        if device.is_some() && live > 0 {
            detail.push_str(&format!(", device memory in use {}", mib(live)));
        }
        let host_limit = host_limit();
        let over = |need, budget, budget_name, hint| OverBudget {
            what: what.to_string(),
            need,
            detail: detail.clone(),
            budget,
            budget_name,
            hint,
        };
        // On a CPU device both sides are the same memory; device memory already held counts.
        let live = if device.is_some() { device_live() } else { 0 };
        let shared = device.is_some_and(|(_, shared)| shared);
        let host_need = if shared {
            self.total().saturating_add(live)
        } else {
            self.host
        };
        if host_need > host_limit {
            return Err(over(host_need, host_limit, "host memory budget", HOST_HINT));
        }
        if let Some((heap, _)) = device {
            let need = self.device.saturating_add(live);
            if need > heap {
                return Err(over(need, heap, "device's memory heap", ""));
            }
        }
        Ok(())
    }
}

const HOST_HINT: &str = ", or raise --memory-limit (TEXMAP_MEMORY_LIMIT)";

/// Device bytes held now by live buffers and images ([`reserve_device`]).
pub fn device_live() -> u64 {
    DEVICE_LIVE.load(Ordering::Relaxed)
}

/// Device bytes held against the budget until dropped ([`reserve_device`]).
#[derive(Debug)]
#[must_use = "dropping the reservation releases it"]
pub struct DeviceReservation(u64);

impl Drop for DeviceReservation {
    fn drop(&mut self) {
        DEVICE_LIVE.fetch_sub(self.0, Ordering::Relaxed);
    }
}

/// Holds `bytes` more of device memory for `what`, refused where the live total would pass the
/// budget: on a CPU device (`device` = the heap and whether device memory is host memory,
/// the device's `memory_side()` pair) the host budget, elsewhere the heap. Each
/// request is also sized before by its [`Estimate`]; this holds the sum of what stays
/// allocated, however many requests make it.
pub fn reserve_device(
    what: &str,
    bytes: u64,
    device: (u64, bool),
) -> Result<DeviceReservation, OverBudget> {
    let (heap, shared) = device;
    let (budget, budget_name, hint) = if shared {
        (host_limit().min(heap), "host memory budget", HOST_HINT)
    } else {
        (heap, "device's memory heap", "")
    };
    let mut live = DEVICE_LIVE.load(Ordering::Relaxed);
    loop {
        let need = live.saturating_add(bytes);
        if need > budget {
            return Err(OverBudget {
                what: what.to_string(),
                need,
                detail: format!("device memory: {} in use, {} more", mib(live), mib(bytes)),
                budget,
                budget_name,
                hint,
            });
        }
        match DEVICE_LIVE.compare_exchange_weak(live, need, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return Ok(DeviceReservation(bytes)),
            Err(now) => live = now,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_suffixes() {
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("512m"), Ok(512 << 20));
        assert_eq!(parse_size("4096"), Ok(4096));
        assert!(parse_size("lots").is_err());
        assert!(parse_size("-1G").is_err());
        assert_eq!(parse_size("0.5K"), Ok(512));
        assert_eq!(parse_size("1.5G"), Ok(3 << 29));
        assert_eq!(parse_size("1"), Ok(1));
    }

    #[test]
    fn sizes_that_round_to_nothing_or_overflow_are_refused_by_name() {
        for (s, why) in [
            ("0.1", "less than one byte"),
            ("0", "less than one byte"),
            ("1e-9K", "less than one byte"),
            ("100.5", "fraction of a byte"),
            ("1e400G", "64-bit"),
            ("17179869184G", "64-bit"),
            ("nan", "not a size"),
            ("inf", "64-bit"),
            ("-0", "positive"),
        ] {
            let e = parse_size(s).unwrap_err();
            assert!(e.contains(why) && e.contains(&format!("{s:?}")), "{s}: {e}");
        }
        // The largest whole count below 2^64 that f64 holds parses.
        assert!(parse_size("16777215G").is_ok());
    }

    #[test]
    fn small_sizes_print_in_bytes_and_kib() {
        assert_eq!(mib(0), "0 bytes");
        assert_eq!(mib(1), "1 byte");
        assert_eq!(mib(1000), "1000 bytes");
        assert_eq!(mib(1536), "1.5 KiB");
        assert_eq!(mib(64 << 20), "64.0 MiB");
        assert_eq!(mib(20 << 30), "20.0 GiB");
    }

    #[test]
    fn totals_count_both_sides_on_a_shared_device() {
        let e = Estimate {
            host: host_limit() / 2 + 1,
            device: host_limit() / 2 + 1,
        };
        assert!(e.check("t", None).is_ok());
        assert!(e.check("t", Some((u64::MAX, false))).is_ok());
        let err = e.check("t", Some((u64::MAX, true))).unwrap_err();
        assert!(err.to_string().contains("host memory budget"), "{err}");
        assert!(e.check("t", Some((1, false))).is_err());
    }
}
