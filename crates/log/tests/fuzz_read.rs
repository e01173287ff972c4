//! Fuzzing the MCAP reader (issue 21 item 7): a valid log with bytes flipped,
//! spans deleted or duplicated, or cut short, is read to what it holds or refused
//! with a `LogError`; never a panic or a hang. 10,000 cases, on an uncompressed and
//! a zstd log.

use std::collections::BTreeMap;
use std::path::PathBuf;

use poise_log::{read_log, LogCompression, LogSink, LoggerConfig, McapLogger};
use proptest::prelude::*;

/// A small log of `samples` ticks, its bytes.
fn log_bytes(compression: LogCompression, samples: usize) -> Vec<u8> {
    let path = std::env::temp_dir().join(format!("poise-fuzz-read-{}-{compression:?}.mcap", std::process::id()));
    let config = LoggerConfig {
        horizon: 8,
        axis_names: vec!["x".into()],
        chunk_size: 2048,
        compression,
        metadata: BTreeMap::from([("source".to_owned(), "fuzz_read".to_owned())]),
        ..LoggerConfig::default()
    };
    let mut logger = McapLogger::create(&path, config).unwrap();
    for k in 0..samples {
        while !logger.record_with(|s| {
            s.t = k as f64 * 0.01;
            for a in s.axes.iter_mut() {
                a.x = k as f64 * 1e-3;
                a.status = "Solved";
                a.source = "Qp";
            }
        }) {
            std::thread::sleep(std::time::Duration::from_micros(100));
        }
    }
    logger.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    bytes
}

#[derive(Debug, Clone)]
enum Damage {
    Flip(usize, u8),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Truncate(usize),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Damage::Flip(i, x)),
        1 => (any::<usize>(), 1usize..64).prop_map(|(i, n)| Damage::Delete(i, n)),
        1 => (any::<usize>(), 1usize..64).prop_map(|(i, n)| Damage::Duplicate(i, n)),
        1 => any::<usize>().prop_map(Damage::Truncate),
    ]
}

fn apply(bytes: &[u8], damages: &[Damage]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for d in damages {
        if b.is_empty() {
            break;
        }
        match *d {
            Damage::Flip(i, x) => {
                let i = i % b.len();
                b[i] ^= x;
            }
            Damage::Delete(i, n) => {
                let i = i % b.len();
                b.drain(i..(i + n).min(b.len()));
            }
            Damage::Duplicate(i, n) => {
                let i = i % b.len();
                let span: Vec<u8> = b[i..(i + n).min(b.len())].to_vec();
                b.splice(i..i, span);
            }
            Damage::Truncate(i) => b.truncate(i % b.len()),
        }
    }
    b
}

fn fuzz(compression: LogCompression, cases: u32) {
    let good = log_bytes(compression, 60);
    let whole = {
        // Per compression: the two tests run at once in one process.
        let path = scratch(&format!("whole-{compression:?}"));
        std::fs::write(&path, &good).unwrap();
        read_log(&path).unwrap()
    };
    let ticks = whole.channels.values().map(|c| c.rows).max().unwrap_or(0);
    assert!(ticks >= 60, "the undamaged log reads whole: {ticks}");
    let path = scratch(&format!("case-{compression:?}"));
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    });
    runner
        .run(&proptest::collection::vec(damage(), 1..4), |damages| {
            std::fs::write(&path, apply(&good, &damages)).unwrap();
            if let Ok(data) = read_log(&path) {
                // What it read is at most what was written.
                prop_assert!(data.channels.values().all(|c| c.rows <= ticks + 60));
            }
            Ok(())
        })
        .unwrap();
}

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("poise-fuzz-read-{name}-{}.mcap", std::process::id()))
}

/// What the fuzzer found: a zstd log whose last chunk's length was flipped to run
/// past the end of the file (`tests/fixtures/fuzz_cut_chunk_huge_size.mcap`). The
/// `mcap` reader took that chunk's header at its word and allocated the 2.9e17
/// bytes it claimed, which aborted the process; now the log reads as cut there.
#[test]
fn the_fuzzers_cut_chunk_claiming_a_huge_size_reads_as_cut() {
    for name in ["fuzz_cut_chunk_huge_size.mcap", "fuzz_cut_chunk_huge_size_2.mcap"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name);
        let data = read_log(&path).expect("a log cut at a chunk reads up to it");
        assert!(data.truncated.is_some(), "{name}");
        // The whole chunks before the cut, every tick in them, in order.
        if let Some(t) = data.channel("/state").and_then(|c| c.numbers("t")) {
            assert!(t.windows(2).all(|w| w[1] > w[0]), "{name}");
        }
    }
}

#[test]
fn a_damaged_uncompressed_log_is_read_or_refused() {
    fuzz(LogCompression::None, 10_000);
}

#[test]
fn a_damaged_zstd_log_is_read_or_refused() {
    fuzz(LogCompression::Zstd, 10_000);
}
