//! The process's CPU time, from `getrusage(RUSAGE_SELF)`: user and system
//! time summed over every thread (flight, link readers and writers,
//! telemetry), which is what the benchmark and pacing figures report.

/// User and system CPU time the process has used so far, s (`None` if
/// `getrusage` fails, which it does not for `RUSAGE_SELF` on Linux).
pub fn process_times() -> Option<(f64, f64)> {
    // SAFETY: getrusage only writes the struct we pass; all-zero bytes are
    // a valid `rusage` (plain integers).
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `ru` is a valid, writable `rusage` for the call's duration.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (rc == 0).then(|| (secs(ru.ru_utime), secs(ru.ru_stime)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_is_finite_and_grows_with_work() {
        let (u0, s0) = process_times().expect("getrusage(RUSAGE_SELF)");
        assert!(u0.is_finite() && s0.is_finite() && u0 >= 0.0 && s0 >= 0.0);
        // Spin until the clock moves (its granularity is a scheduler tick).
        let t = std::time::Instant::now();
        let mut x = 0u64;
        loop {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            let (u, s) = process_times().expect("getrusage");
            if u + s > u0 + s0 {
                break;
            }
            assert!(t.elapsed().as_secs() < 5, "CPU time did not advance ({x})");
        }
    }
}
