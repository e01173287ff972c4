//! What the command line accepts (issue 21's "bounded, validated inputs"): the
//! value parsers of the numeric flags (finite, and in range, before anything is
//! built from them: a `Duration` of NaN panics, a duration of 10⁹ s aborts on
//! allocation), and the memory budget a run is checked against before it
//! allocates its traces.

/// The most memory a command may plan to allocate for its traces, bytes
/// (`POISE_MEMORY_BUDGET_GB` overrides it).
pub const DEFAULT_MEMORY_BUDGET: f64 = 2.0 * (1u64 << 30) as f64;

fn number(s: &str) -> Result<f64, String> {
    let x: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{s} is not finite"))
    }
}

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let x = number(s)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be > 0, got {s}"))
    }
}

/// A finite number ≥ 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let x = number(s)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("must be ≥ 0, got {s}"))
    }
}

/// A finite number in [lo, hi].
pub fn in_range(s: &str, lo: f64, hi: f64) -> Result<f64, String> {
    let x = number(s)?;
    if (lo..=hi).contains(&x) {
        Ok(x)
    } else {
        Err(format!("must be in [{lo}, {hi}], got {s}"))
    }
}

/// A time step, s: in [1 µs, 1 s].
pub fn time_step(s: &str) -> Result<f64, String> {
    in_range(s, 1e-6, 1.0)
}

/// The budget in bytes: [`DEFAULT_MEMORY_BUDGET`] unless `POISE_MEMORY_BUDGET_GB`
/// says otherwise.
pub fn memory_budget() -> f64 {
    std::env::var("POISE_MEMORY_BUDGET_GB")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|gb| gb.is_finite() && *gb > 0.0)
        .map_or(DEFAULT_MEMORY_BUDGET, |gb| gb * (1u64 << 30) as f64)
}

/// Refuses `count` items of `bytes_each` bytes (what `what` would store) when they
/// exceed the memory budget, naming the flag that sets the count.
pub fn check_memory(what: &str, flag: &str, count: f64, bytes_each: f64) -> anyhow::Result<()> {
    let bytes = count * bytes_each;
    let budget = memory_budget();
    if bytes.is_finite() && bytes <= budget {
        return Ok(());
    }
    anyhow::bail!(
        "{what} would need {:.1} GB ({count:.3e} × {bytes_each} B), over the {:.1} GB budget: lower {flag} \
         (or raise POISE_MEMORY_BUDGET_GB)",
        bytes / 1e9,
        budget / 1e9
    )
}

/// Checks, before a run, that its output files can be written (`files`: each
/// may be created or appended to; a file this creates is removed again) and its
/// output directories created (`dirs`), so that a bad path fails at once and not
/// after the run.
pub fn check_outputs(files: &[Option<&std::path::Path>], dirs: &[Option<&std::path::Path>]) -> anyhow::Result<()> {
    use anyhow::Context as _;
    for path in files.iter().flatten() {
        if path.is_dir() {
            anyhow::bail!("cannot write {}: it is a directory", path.display());
        }
        let existed = path.exists();
        std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if !existed {
            let _ = std::fs::remove_file(path);
        }
    }
    for dir in dirs.iter().flatten() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsers_refuse_what_is_not_finite_or_out_of_range() {
        assert_eq!(positive("2.5"), Ok(2.5));
        for bad in ["nan", "inf", "-inf", "0", "-1", "x", ""] {
            assert!(positive(bad).is_err(), "{bad}");
        }
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-5").is_err() && non_negative("NaN").is_err());
        assert!(time_step("1e-300").is_err() && time_step("5e-4").is_ok());
        assert!(positive("1e300").is_ok() && positive("1e400").is_err());
    }

    #[test]
    fn the_budget_refuses_a_run_too_large_to_store() {
        assert!(check_memory("the trace", "--duration", 1e6, 100.0).is_ok());
        let err = check_memory("the trace", "--duration", 1e11, 100.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("--duration") && err.contains("budget"), "{err}");
        assert!(check_memory("the trace", "--duration", f64::INFINITY, 1.0).is_err());
    }
}
