//! `ridelab run`: the report's contract.

use ridelab_server::cli::try_main;

fn cli(args: &[&str]) -> Result<String, ridelab_server::cli::CliError> {
    let mut argv = vec!["ridelab".to_string()];
    argv.extend(args.iter().map(|s| s.to_string()));
    let mut out = Vec::new();
    try_main(&argv, &mut out)?;
    Ok(String::from_utf8(out).unwrap())
}

const SERIES: [&str; 12] = [
    "t",
    "road_front",
    "road_rear",
    "cabin_acc",
    "pitch_rate",
    "pressure_load",
    "p_a",
    "p_b",
    "boom_angle",
    "cylinder_position",
    "valve_cmd",
    "flow",
];
const METRICS: [&str; 8] = [
    "cabin_acc_rms",
    "cabin_acc_peak_to_peak",
    "pressure_load_rms",
    "boom_angle_max_dev_deg",
    "boom_angle_final_dev_deg",
    "iso_aw",
    "iso_vdv",
    "iso_mtvv",
];

#[test]
fn json_report_has_the_documented_shape() {
    let out = cli(&["run", "--preset", "case1", "--set", "sim.duration=3"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["model_version"], ridelab_model::MODEL_VERSION);
    assert_eq!(v["scenario"]["sim"]["duration"], 3.0);
    let none = &v["results"]["none"];
    for m in METRICS {
        assert!(none["metrics"][m].is_number(), "metric {m} missing");
    }
    let n = none["series"]["t"].as_array().unwrap().len();
    assert_eq!(n, samples(3.0));
    for s in SERIES {
        assert_eq!(none["series"][s].as_array().map(|a| a.len()), Some(n), "series {s}");
    }
    assert_eq!(v["units"]["cabin_acc"], "m/s^2");
}

#[test]
fn modes_add_reductions_against_none() {
    let out = cli(&["run", "--preset", "case1", "--modes", "none,prc", "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["results"]["none"]["series"].is_null());
    let none = v["results"]["none"]["metrics"]["cabin_acc_rms"].as_f64().unwrap();
    let prc = v["results"]["prc"]["metrics"]["cabin_acc_rms"].as_f64().unwrap();
    let red = v["reductions"]["prc"]["cabin_acc_rms"].as_f64().unwrap();
    assert!((red - 100.0 * (prc - none) / none).abs() < 1e-9);
}

#[test]
fn csv_output_parses_with_one_column_per_mode_and_series() {
    let out = cli(&["run", "--preset", "case2", "--set", "sim.duration=1", "--format", "csv"]).unwrap();
    let mut lines = out.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t");
    assert!(header.contains(&"none.cabin_acc"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), samples(1.0));
    assert!(rows.iter().all(|r| r.len() == header.len()));
}

#[test]
fn set_overrides_reach_the_run_and_bad_ones_are_usage_errors() {
    let out =
        cli(&["run", "--preset", "flat", "--set", "sim.dt=0.0005", "--set", "road.speed=2.5", "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["scenario"]["sim"]["dt"], 0.0005);
    assert_eq!(v["scenario"]["road"]["speed"], 2.5);
    let e = cli(&["run", "--set", "sim.nope=1"]).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("sim.nope"), "{e}");
    let e = cli(&["run", "--preset", "nowhere"]).unwrap_err();
    assert!(e.to_string().contains("case1"), "{e}");
    let e = cli(&["run", "--modes", "none,fast"]).unwrap_err();
    assert!(e.to_string().contains("fast"));
}

#[test]
fn every_preset_runs_from_the_cli() {
    for p in ["flat", "case1", "case2", "driveway"] {
        let out = cli(&["run", "--preset", p, "--no-series", "--set", "sim.duration=2"]).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert!(v["results"]["none"]["metrics"]["cabin_acc_rms"].as_f64().unwrap().is_finite(), "{p}");
    }
}

#[test]
fn calibrate_fits_a_measured_csv_and_names_bad_input() {
    // "Measured": case 1 on a 4 s run with a stiffer tire than the default.
    let mut s = ridelab_model::presets::case1();
    s.sim.duration = 4.0;
    s.tires.vertical_stiffness = 1.15e6;
    let r = ridelab_model::run(&s, ridelab_model::Mode::None).unwrap().series;
    let dir = std::env::temp_dir().join(format!("ridelab-cli-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("bump.csv");
    let mut text = String::from("t,cabin_acc,p_a\n");
    for i in 0..r.t.len() {
        text += &format!("{},{},{}\n", r.t[i], r.cabin_acc[i], r.p_a[i]);
    }
    std::fs::write(&csv, text).unwrap();
    let spec = dir.join("spec.json");
    std::fs::write(
        &spec,
        r#"{"parameters": [{"path": "tires.vertical_stiffness", "min": 5e5, "max": 2e6}], "runs": [], "max_evaluations": 40}"#,
    )
    .unwrap();
    let (spec_s, csv_s) = (spec.to_str().unwrap(), csv.to_str().unwrap());
    let out = cli(&["calibrate", spec_s, "--measured", csv_s, "--set", "sim.duration=4", "--quiet"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let k = v["estimates"][0]["value"].as_f64().unwrap();
    assert!((k / 1.15e6 - 1.0).abs() < 1e-3, "noise-free data give the stiffness back: {k}");
    assert!(v["runs"][0]["after"][0]["correlation"].as_f64().unwrap() > 0.999);
    // `run --measured` reports each mode's fit: the true parameters reproduce the CSV.
    let out = cli(&[
        "run",
        "--measured",
        csv_s,
        "--no-series",
        "--set",
        "sim.duration=4",
        "--set",
        "tires.vertical_stiffness=1.15e6",
    ])
    .unwrap();
    let rep: serde_json::Value = serde_json::from_str(&out).unwrap();
    let fits = rep["measured"]["none"].as_array().unwrap();
    assert_eq!(fits.len(), 2, "cabin_acc and p_a");
    for f in fits {
        assert!(f["normalized_rms_error"].as_f64().unwrap() < 1e-9 && f["peak_time_error"] == 0.0, "{f}");
    }
    // A bad CSV is a usage error (exit code 2) naming the run, line and column.
    std::fs::write(&csv, "t,cabin_acc\n0,1\n0.1,oops\n").unwrap();
    let e = cli(&["calibrate", spec_s, "--measured", csv_s, "--quiet"]).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("runs[0].csv") && e.to_string().contains("line 3"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The README's example report: its numbers are a real run's, and it names every metric and
/// series the report has.
#[test]
fn the_readme_report_example_is_a_real_run() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let block = readme
        .split("<!-- report-example -->")
        .nth(1)
        .and_then(|b| b.split("<!-- /report-example -->").next())
        .expect("README.md has the report example");
    let out = cli(&["run", "--preset", "case1", "--modes", "none,arc,prc", "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(block.contains(&format!("\"model_version\": \"{}\"", ridelab_model::MODEL_VERSION)));
    for mode in ["none", "arc", "prc"] {
        let m = &v["results"][mode]["metrics"];
        let line = format!(
            "\"cabin_acc_rms\": {:.3}, \"pressure_load_rms\": {:.0}, \"boom_angle_final_dev_deg\": {:.3}",
            m["cabin_acc_rms"].as_f64().unwrap(),
            m["pressure_load_rms"].as_f64().unwrap(),
            m["boom_angle_final_dev_deg"].as_f64().unwrap()
        );
        assert!(block.contains(&line), "README's {mode} metrics should read {line}");
    }
    for mode in ["arc", "prc"] {
        let r = &v["reductions"][mode];
        let line = format!(
            "\"{mode}\": {{ \"cabin_acc_rms\": {:.1}, \"pressure_load_rms\": {:.1}",
            r["cabin_acc_rms"].as_f64().unwrap(),
            r["pressure_load_rms"].as_f64().unwrap()
        );
        assert!(block.contains(&line), "README's {mode} reductions should read {line}");
    }
    let full = cli(&["run", "--preset", "case1", "--modes", "arc,prc", "--set", "sim.duration=0.1"]).unwrap();
    let full: serde_json::Value = serde_json::from_str(&full).unwrap();
    for (_, r) in full["results"].as_object().unwrap() {
        for name in r["series"].as_object().unwrap().keys() {
            assert!(block.contains(&format!("\"{name}\"")), "README's example lacks series {name}");
        }
    }
    for name in ridelab_model::metrics::METRIC_NAMES {
        assert!(readme.contains(&format!("`{name}`")), "README does not name metric {name}");
    }
}

#[test]
fn a_scenario_file_may_replace_the_presets_road_profile_with_another_kind() {
    // The preset's front road is a bump; the file's is a custom profile: it replaces the bump
    // whole (the bump's height, length and position are not merged into it).
    let dir = std::env::temp_dir().join(format!("ridelab-cli-custom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("custom.json");
    std::fs::write(
        &file,
        r#"{"road": {"front": {"kind": "custom", "points": [[0, 0], [3, 0], [3.5, 0.02], [4, 0]]}}}"#,
    )
    .unwrap();
    let out = cli(&["run", "--preset", "case1", "--scenario", file.to_str().unwrap(), "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["scenario"]["road"]["front"]["kind"], "custom");
    assert!(v["scenario"]["road"]["front"].get("height").is_none());
    // The same kind merges field by field: the preset's length and position stay.
    std::fs::write(&file, r#"{"road": {"front": {"kind": "bump", "height": 0.02}}}"#).unwrap();
    let out = cli(&["run", "--preset", "case2", "--scenario", file.to_str().unwrap(), "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let case2 = serde_json::to_value(ridelab_model::presets::case2()).unwrap();
    assert_eq!(v["scenario"]["road"]["front"]["height"], 0.02);
    assert_eq!(v["scenario"]["road"]["front"]["length"], case2["road"]["front"]["length"]);
    assert_eq!(v["scenario"]["road"]["speed"], case2["road"]["speed"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_resolution_attributes_each_error_to_the_patch_or_the_override() {
    use ridelab_model::validate::Origin;
    let base = ridelab_model::presets::case1();
    let patch = serde_json::json!({"sim": {"dt": -1.0}});
    let e = ridelab_model::resolve(&base, Some(&patch), &[("road.front.height".into(), "NaN".into())]).unwrap_err();
    let mut got: Vec<(Origin, String)> = e.errors.iter().map(|(o, f)| (*o, f.path.clone())).collect();
    got.sort_by(|a, b| a.1.cmp(&b.1));
    assert_eq!(got, vec![(Origin::Override, "road.front.height".to_string())], "serde stops at the first type error");
    let e = ridelab_model::resolve(&base, Some(&patch), &[("road.speed".into(), "-2".into())]).unwrap_err();
    let s = e.prefixed("scenario.", "set.");
    let mut paths: Vec<&str> = s.errors.iter().map(|f| f.path.as_str()).collect();
    paths.sort();
    assert!(paths.contains(&"scenario.sim.dt") && paths.contains(&"set.road.speed"), "{paths:?}");
}

#[test]
fn robust_prints_distributions_and_shares_and_names_bad_input() {
    let out =
        cli(&["robust", "--preset", "case1", "--samples", "6", "--seed", "2", "--quiet", "--set", "sim.duration=4"])
            .unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["samples"], 6);
    let sp = &v["metrics"]["arc"]["cabin_acc_rms"];
    for k in ["mean", "sd", "min", "p5", "p50", "p95", "max"] {
        assert!(sp[k].is_number(), "{k}: {sp}");
    }
    let cab = v["beats"].as_array().unwrap().iter().find(|b| b["metric"] == "cabin_acc_rms").unwrap();
    assert!(cab["arc_vs_none"].as_f64().unwrap() >= 0.0);
    // The same seed prints the same report; the table form names its columns.
    let again =
        cli(&["robust", "--preset", "case1", "--samples", "6", "--seed", "2", "--quiet", "--set", "sim.duration=4"])
            .unwrap();
    assert_eq!(out, again);
    let table = cli(&[
        "robust",
        "--preset",
        "case1",
        "--samples",
        "3",
        "--quiet",
        "--format",
        "table",
        "--set",
        "sim.duration=3",
    ])
    .unwrap();
    assert!(table.contains("| ARC | Cab acceleration RMS |") && table.contains("ARC beats no control"), "{table}");
    // A bad spec is a usage error (exit code 2) naming the field.
    let dir = std::env::temp_dir().join(format!("ridelab-robust-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("u.json");
    std::fs::write(&f, r#"[{"path": "valve.flow_gain", "kind": "normal_relative", "rel": 2}]"#).unwrap();
    let e = cli(&["robust", "--samples", "2", "--quiet", "--uncertain", f.to_str().unwrap()]).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("uncertain[0].rel"), "{e}");
    std::fs::write(&f, r#"[{"path": "valve.flow_gain", "kind": "triangular"}]"#).unwrap();
    let e = cli(&["robust", "--samples", "2", "--quiet", "--uncertain", f.to_str().unwrap()]).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("triangular"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_adds_spectra_and_the_daily_exposure_when_asked() {
    let out = cli(&[
        "run",
        "--preset",
        "driveway",
        "--modes",
        "none,arc",
        "--no-series",
        "--spectra",
        "4",
        "--set",
        "sim.duration=8",
    ])
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let sp = &v["spectra"]["arc"];
    let f = sp["cab_psd"]["f"].as_array().unwrap();
    assert!(f.len() > 100 && sp["cab_psd"]["v"].as_array().unwrap().len() == f.len());
    // The spectrum's a_w is the time-domain metric's, within the estimate's bias (the Welch
    // segments' window and the record's ends): 10 %.
    let (from_psd, metric) =
        (sp["a_w_from_psd"].as_f64().unwrap(), v["results"]["arc"]["metrics"]["iso_aw"].as_f64().unwrap());
    assert!((from_psd / metric - 1.0).abs() < 0.1, "a_w {from_psd} from the PSD, {metric} in time");
    assert_eq!(sp["exposure"]["daily_hours"], 4.0);
    assert!(sp["exposure"]["zone"].is_string());
    // Without the option, no spectra; as CSV, a frequency column and three per mode.
    let plain: serde_json::Value =
        serde_json::from_str(&cli(&["run", "--preset", "case1", "--no-series", "--set", "sim.duration=2"]).unwrap())
            .unwrap();
    assert!(plain.get("spectra").is_none());
    let csv = cli(&[
        "run",
        "--preset",
        "driveway",
        "--modes",
        "none,arc",
        "--spectra",
        "8",
        "--format",
        "spectra-csv",
        "--set",
        "sim.duration=4",
    ])
    .unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "f_hz,none.cab_psd,none.cab_psd_wk,none.transmissibility,arc.cab_psd,arc.cab_psd_wk,arc.transmissibility"
    );
    assert!(csv.lines().count() > 30, "{} rows", csv.lines().count());
    assert_eq!(cli(&["run", "--spectra", "30"]).unwrap_err().exit_code(), 2);
    assert_eq!(cli(&["run", "--format", "spectra-csv"]).unwrap_err().exit_code(), 2);
}

/// Output samples of a run of `duration` s at the default output interval (both ends included).
fn samples(duration: f64) -> usize {
    (duration / ridelab_model::scenario::Sim::default().output_dt).round() as usize + 1
}

#[test]
fn json_is_compact_off_a_terminal_or_when_asked_and_pretty_when_asked() {
    let args = ["run", "--preset", "case1", "--set", "sim.duration=1", "--no-series"];
    // The tests' stdout is not a terminal: compact by default, one line.
    let plain = cli(&args).unwrap();
    let compact = cli(&[&args[..], &["--compact"]].concat()).unwrap();
    let pretty = cli(&[&args[..], &["--pretty"]].concat()).unwrap();
    assert_eq!(plain, compact);
    assert_eq!(compact.lines().count(), 1, "one line");
    assert!(pretty.lines().count() > 50 && pretty.len() > compact.len() * 5 / 4, "indented");
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&compact).unwrap(), serde_json::from_str(&pretty).unwrap());
    assert_eq!(a, b, "the same report");
    assert!(cli(&[&args[..], &["--compact", "--pretty"]].concat()).is_err(), "one or the other");
}

#[test]
fn every_surface_runs_the_same_modes_when_none_are_named() {
    let out = cli(&["run", "--preset", "case1", "--set", "sim.duration=1", "--no-series"]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let ran: Vec<&str> = v["results"].as_object().unwrap().keys().map(String::as_str).collect();
    let default: Vec<&str> = ridelab_model::Mode::DEFAULT.iter().map(|m| m.name()).collect();
    let mut sorted = default.clone();
    sorted.sort_unstable();
    assert_eq!(ran, sorted, "the CLI's default is Mode::DEFAULT");
    assert_eq!(default, ["none", "arc", "prc"], "the comparison");
}

#[test]
fn an_implausible_value_runs_and_the_report_says_so() {
    let out = cli(&["run", "--preset", "case1", "--set", "sim.duration=1", "--set", "prc.precharge=40", "--no-series"])
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let w = &v["warnings"];
    assert_eq!(w.as_array().map(Vec::len), Some(1), "{w}");
    assert_eq!((w[0]["path"].as_str(), w[0]["value"].as_f64()), (Some("prc.precharge"), Some(40.0)));
    assert!(w[0]["rule"].as_str().unwrap().contains("plausible"), "{w}");
    // PRC ran on 40 Pa: figures, not an error (the warning is the point).
    assert!(v["results"]["prc"]["metrics"]["cabin_acc_rms"].as_f64().unwrap() > 0.0);
    let out = cli(&["run", "--preset", "case1", "--set", "sim.duration=1", "--no-series"]).unwrap();
    assert!(!out.contains("\"warnings\""), "a plausible scenario carries none");
}
