//! `headcal export icub` as a technician runs it: a report from `headcal calibrate --json`
//! (or a session recording) and a head calibrator file laid out like a real iCub's (the
//! core's hand-written imitation of robots-configuration iCubGenova02's head-calib.xml).

use headcal_testkit::serve::{Bridge, temp_dir};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

const CALIB: &str = include_str!("../../core/src/export/icub_calib/testdata/genova02.xml");
/// The neck's values of calibrationDelta in that file (degrees).
const OLD: [f64; 3] = [5.2, -1.3, 7.4];

fn headcal(args: &[&str], stdin: Option<&Path>) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    if let Some(p) = stdin {
        c.stdin(std::fs::File::open(p).unwrap());
    }
    c.output().expect("run headcal")
}

/// `headcal export icub --calib CALIB --report REPORT` and the further arguments.
fn export(calib: &Path, report: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "export",
        "icub",
        "--calib",
        calib.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    headcal(&args, None)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A folder with `head-calib.xml` and the report of a simulated calibration.
fn setup(tag: &str) -> (PathBuf, PathBuf, PathBuf, Value) {
    let dir = temp_dir(tag);
    let calib = dir.join("head-calib.xml");
    std::fs::write(&calib, CALIB).unwrap();
    let out = headcal(
        &[
            "calibrate",
            "--robot",
            "sim",
            "--offsets",
            "3,-2,1.5",
            "--samples",
            "10",
            "--seed",
            "4",
            "--json",
        ],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report = dir.join("report.json");
    std::fs::write(&report, &out.stdout).unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    (dir, calib, report, v)
}

/// The values of calibrationDelta in a file.
fn deltas(xml: &str) -> Vec<f64> {
    let line = xml
        .lines()
        .find(|l| l.contains("\"calibrationDelta\""))
        .unwrap();
    let inner = line.split('>').nth(1).unwrap().split('<').next().unwrap();
    inner
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

fn offsets_deg(v: &Value) -> [f64; 3] {
    ["tilt", "swing", "pan"].map(|k| v["report"]["offsets"][k].as_f64().unwrap().to_degrees())
}

/// Only the calibrationDelta line differs between two texts.
fn only_the_delta_line_differs(a: &str, b: &str) {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    assert_eq!(a.len(), b.len());
    let diff: Vec<&str> = (0..a.len())
        .filter(|&i| a[i] != b[i])
        .map(|i| a[i])
        .collect();
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert!(diff[0].contains("\"calibrationDelta\""), "{diff:?}");
}

#[test]
fn writes_the_patched_file_and_prints_the_diff() {
    let (dir, calib, report, v) = setup("export-o");
    let out_xml = dir.join("out.xml");
    let out = export(&calib, &report, &["-o", out_xml.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let patched = std::fs::read_to_string(&out_xml).unwrap();
    only_the_delta_line_differs(CALIB, &patched);
    assert_eq!(
        std::fs::read_to_string(&calib).unwrap(),
        CALIB,
        "--calib untouched"
    );
    // The new delta: old minus theta0 in degrees (signs +1), to 0.001 degrees.
    let d = deltas(&patched);
    let o = offsets_deg(&v);
    for k in 0..3 {
        assert!(
            (d[k] - (OLD[k] - o[k])).abs() <= 0.0005 + 1e-9,
            "joint {k}: {} vs {}",
            d[k],
            OLD[k] - o[k]
        );
    }
    assert_eq!(&d[3..], &[-10.1, 3.0, 2.5]);
    // The diff on stdout, one line out and one in.
    let diff = text(&out.stdout);
    assert!(diff.starts_with("--- "), "{diff}");
    assert_eq!(
        diff.lines().filter(|l| l.starts_with("-  ")).count(),
        1,
        "{diff}"
    );
    assert_eq!(
        diff.lines().filter(|l| l.starts_with("+  ")).count(),
        1,
        "{diff}"
    );
    assert!(text(&out.stderr).contains("tilt "), "a summary on stderr");
}

#[test]
fn without_o_the_file_goes_to_stdout_and_nothing_is_overwritten() {
    let (dir, calib, report, _) = setup("export-stdout");
    let out = headcal(
        &["export", "icub", "--calib", calib.to_str().unwrap()],
        Some(&report),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    only_the_delta_line_differs(CALIB, &text(&out.stdout));
    assert!(text(&out.stderr).contains("+++ "), "the diff on stderr");
    assert_eq!(std::fs::read_to_string(&calib).unwrap(), CALIB);
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        2,
        "no other file written"
    );
    // --in-place writes the same bytes over the original.
    let again = export(&calib, &report, &["--in-place"]);
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(std::fs::read_to_string(&calib).unwrap(), text(&out.stdout));
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        2,
        "no temporary file left"
    );
}

#[test]
fn a_reversed_joint_sign_reverses_its_correction() {
    let (_dir, calib, report, v) = setup("export-signs");
    let out = export(&calib, &report, &["--signs", "-1,1,1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let d = deltas(&text(&out.stdout));
    let o = offsets_deg(&v);
    assert!(
        (d[0] - (OLD[0] + o[0])).abs() <= 0.0005 + 1e-9,
        "{} vs {}",
        d[0],
        OLD[0] + o[0]
    );
    assert!((d[1] - (OLD[1] - o[1])).abs() <= 0.0005 + 1e-9);
}

#[test]
fn refuses_a_report_that_did_not_converge() {
    let (dir, calib, _, mut v) = setup("export-refused");
    v["report"]["verdict"] =
        serde_json::json!({"status": "not_converged", "reason": "residual too high"});
    let bad = dir.join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let out_xml = dir.join("out.xml");
    let out = export(&calib, &bad, &["-o", out_xml.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("did not converge"),
        "{}",
        text(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    assert!(!out_xml.exists());
}

#[test]
fn refuses_a_file_without_calibration_delta() {
    let (dir, calib, report, _) = setup("export-nodelta");
    let line = CALIB
        .lines()
        .find(|l| l.contains("\"calibrationDelta\""))
        .unwrap();
    std::fs::write(&calib, CALIB.replace(line, "")).unwrap();
    let out = export(&calib, &report, &["--in-place"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("calibrationDelta"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&calib).unwrap(),
        CALIB.replace(line, "")
    );
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
}

/// Exports a recording's report into a fresh copy of the calibrator file: exit code, stdout.
fn export_recording(rec: &Path, tag: &str) -> (Option<i32>, String, String) {
    let dir = temp_dir(tag);
    let calib = dir.join("head-calib.xml");
    std::fs::write(&calib, CALIB).unwrap();
    let out = export(&calib, rec, &[]);
    (out.status.code(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn a_recorded_session_exports_the_report_it_stored_with_its_zero() {
    let bridge = Bridge::start(BIN, &["--time-scale", "20", "--sim-seed", "9"]);
    let out = bridge.calibrate(&[
        "--method",
        "designed",
        "--samples",
        "10",
        "--json",
        "--apply-zero",
    ]);
    let code = out.status.code();
    assert!(matches!(code, Some(0 | 3)), "{}", text(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let recs = bridge.recordings();
    assert_eq!(recs.len(), 1, "{recs:?}");
    let (rc, first, err) = export_recording(&recs[0], "export-rec1");
    // A converged calibration exports; one that did not is refused the same way.
    assert_eq!(rc, code, "{err}");
    if code != Some(0) {
        return;
    }
    let d1 = deltas(&first);
    let o = offsets_deg(&v);
    for k in 0..3 {
        assert!(
            (d1[k] - (OLD[k] - o[k])).abs() <= 0.0005 + 1e-9,
            "joint {k}"
        );
    }
    // The zero was applied: a second session measures from it, and its recording says so;
    // exported, it lands where the first did (within the two runs' noise).
    let out = bridge.calibrate(&["--method", "designed", "--samples", "10", "--json"]);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{}",
        text(&out.stderr)
    );
    let v2: Value = serde_json::from_slice(&out.stdout).unwrap();
    let recs = bridge.recordings();
    assert_eq!(recs.len(), 2, "{recs:?}");
    let zero_of = |p: &PathBuf| -> [f64; 3] {
        let text = std::fs::read_to_string(p).unwrap();
        let start: Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        ["tilt", "swing", "pan"].map(|k| start["zero"][k].as_f64().unwrap())
    };
    let second = recs
        .iter()
        .find(|r| zero_of(r) != [0.0; 3])
        .expect("the second session's recording starts with the applied zero");
    let (rc, again, err) = export_recording(second, "export-rec2");
    if out.status.code() != Some(0) {
        assert_eq!(rc, Some(3), "{err}");
        return;
    }
    assert_eq!(rc, Some(0), "{err}");
    assert!(err.contains("measured from an applied zero"), "{err}");
    let d2 = deltas(&again);
    for k in 0..3 {
        let sigma = ["tilt", "swing", "pan"].map(|j| v["report"]["sigma"][j].as_f64().unwrap())[k]
            .hypot(["tilt", "swing", "pan"].map(|j| v2["report"]["sigma"][j].as_f64().unwrap())[k])
            .to_degrees();
        assert!(
            (d2[k] - d1[k]).abs() <= 4.0 * sigma + 0.1,
            "joint {k}: {} vs {} (sigma {sigma})",
            d2[k],
            d1[k]
        );
    }
}

#[test]
fn a_pan_the_data_cannot_determine_is_said_and_left_out_of_the_file() {
    // The head starts nearly upright: the paper's systematic method reads pan from that
    // pose alone, where pan does not show (issue 20: pans from -117 to +101 degrees, each
    // "converged").
    let dir = temp_dir("export-undetermined-pan");
    let calib = dir.join("head-calib.xml");
    std::fs::write(&calib, CALIB).unwrap();
    for seed in ["1", "2", "3"] {
        let args = [
            "calibrate",
            "--method",
            "systematic",
            "--offsets",
            "0.2,-0.2,-0.3",
            "--seed",
            seed,
        ];
        let out = headcal(&args, None);
        let said = text(&out.stdout);
        assert!(
            said.contains("pan cannot be determined from these poses"),
            "seed {seed}: {said}"
        );
        assert!(said.contains("do not apply it"), "{said}");
        let mut json_args = args.to_vec();
        json_args.push("--json");
        let out = headcal(&json_args, None);
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["report"]["undetermined"][0]["joint"], "pan", "{v}");
        let report = dir.join(format!("report-{seed}.json"));
        std::fs::write(&report, &out.stdout).unwrap();
        let out_xml = dir.join(format!("out-{seed}.xml"));
        let out = export(&calib, &report, &["-o", out_xml.to_str().unwrap()]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let err = text(&out.stderr);
        assert!(err.contains("is left as it was"), "{err}");
        let d = deltas(&std::fs::read_to_string(&out_xml).unwrap());
        let o = offsets_deg(&v);
        // Tilt and swing corrected, pan's delta kept as it was.
        for k in 0..2 {
            assert!((d[k] - (OLD[k] - o[k])).abs() <= 0.0005 + 1e-9, "joint {k}");
        }
        assert_eq!(
            d[2], OLD[2],
            "pan untouched although the estimate said {}",
            o[2]
        );
    }
}
