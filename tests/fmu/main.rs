//! The FMU (`cargo xtask fmu`, wasm-core/fmu) checked by FMPy, a tool no one here wrote:
//! tests/fmu/check.py validates it, compares its built-in ARC with `ridelab run` on case 1 and
//! case 2, and closes its loop with a Python re-statement of ARC (tests/fmu/arc.py); then the
//! example python/examples/own_controller.py runs its controller through the FMU. Needs
//! RIDELAB_FMU (the archive), RIDELAB_FMPY_PYTHON (a Python with fmpy and the ridelab wheel)
//! and RIDELAB_BIN (the CLI): `cargo xtask test` builds and installs them.

fn env(name: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| panic!("{name} (cargo xtask test sets it)"))
}

fn python(args: &[&str]) -> String {
    let out = std::process::Command::new(env("RIDELAB_FMPY_PYTHON")).args(args).output().expect("python runs");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{args:?} failed:\n{text}");
    text
}

#[test]
#[ignore = "needs the FMU and FMPy (cargo xtask test builds and installs them)"]
fn fmpy_validates_the_fmu_and_its_runs_equal_the_clis_and_a_python_arcs() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let said = python(&[&format!("{root}/tests/fmu/check.py"), &env("RIDELAB_FMU"), &env("RIDELAB_BIN")]);
    assert!(said.contains("every FMU check passed"), "{said}");
    // The example's own controller through the FMU in FMPy: the Plant's figure.
    let said = python(&[&format!("{root}/python/examples/own_controller.py"), "--fmu", &env("RIDELAB_FMU")]);
    for line in said.lines().filter(|l| l.contains("through the FMU")) {
        let figures: Vec<&str> = line
            .split_whitespace()
            .map(|w| w.trim_matches(|c: char| !c.is_ascii_digit()))
            .filter(|w| w.contains('.'))
            .collect();
        assert!(figures.len() == 2 && figures[0] == figures[1], "the FMU and the Plant disagree: {line}");
    }
    assert_eq!(said.matches("through the FMU").count(), 2, "{said}");
}
