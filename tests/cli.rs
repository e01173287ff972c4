//! The `poise` binary end to end: `analyze` and `plan` write valid JSON and SVG.

use std::process::Command;

fn poise(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(args)
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "poise {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("poise-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn assert_svg(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
        "{} is no SVG",
        path.display()
    );
    assert!(text.contains("<polyline"), "{} has no data", path.display());
}

#[test]
fn analyze_prints_the_table_and_writes_json_and_svg() {
    let dir = temp_dir("analyze");
    let json = dir.join("study.json");
    let out = poise(&[
        "analyze",
        "--horizons",
        "1.5,2.5",
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    for row in [
        "A-CP", "B-CP", "C-CP", "C-COP", "D'-CP", "D'-COP", "D-CP", "D-COP", "E-CP", "E-COP",
    ] {
        assert!(out.lines().any(|l| l.starts_with(row)), "row {row} missing:\n{out}");
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 20);
    let d = rows
        .iter()
        .find(|r| r["formulation"] == "D" && r["output"] == "cop" && r["n"] == 250)
        .unwrap();
    assert!(d["cn"].as_f64().unwrap() > 1.0 && d["past_inv_eps"] == false && d["horizon_s"] == 2.5);
    assert_eq!(doc["params"]["zc"], 1.05);
    assert_svg(&dir.join("fig4_condition_number.svg"));
    assert_svg(&dir.join("fig5_bt_last_row.svg"));
}

#[test]
fn plan_reports_and_writes_csv_json_svg() {
    let dir = temp_dir("plan");
    let csv = dir.join("plan.csv");
    let json = dir.join("plan.json");
    let out = poise(&[
        "plan",
        "--duration",
        "5",
        "--formulation",
        "E",
        "--pd-max",
        "0.8",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(out.contains("Solved"), "{out}");
    let lines = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(lines, 502, "header + N + 1 rows");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc.as_array().unwrap().len(), 2, "E beside D");
    assert_svg(&dir.join("plan.svg"));
}

#[test]
fn bad_arguments_fail_with_a_message() {
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["plan", "--formulation", "Z"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown formulation"));
    let out = Command::new(env!("CARGO_BIN_EXE_poise"))
        .args(["analyze", "--dt=-1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("dt"));
}
