//! Build helper. `cargo xtask serve` builds everything and serves the app; `cargo xtask test`
//! checks formatting, lints with clippy (native and wasm32, warnings as errors, in the same
//! builds) and runs every test (native, the API fuzz test, browser end-to-end in Chromium and
//! Firefox, which also checks the shipped WASM against the native model). Both
//! install what they need: the wasm32 target (wasm-bindgen's glue is generated in-process by
//! the pinned `wasm-bindgen-cli-support`), and for the tests Debian's chromium,
//! chromium-driver and firefox-esr, geckodriver built from crates.io, schemathesis,
//! openapi-python-client, maturin, NumPy and pytest from PyPI (the Python package's wheel is
//! built and tested too), openapi-typescript and TypeScript from npm (clients generated from
//! the served OpenAPI document are run and type-checked).
//! `cargo xtask wheel` builds the Python package's release wheel into target/wheels/release.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

type Result<T> = std::result::Result<T, String>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match try_main(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

fn try_main(args: &[String]) -> Result<()> {
    let root = root();
    std::env::set_current_dir(&root).map_err(|e| e.to_string())?;
    match args.first().map(String::as_str) {
        Some("serve") => {
            let (release, options) = serve_args(&args[1..]);
            serve(&root, release, &options)
        }
        Some("wasm") => wasm(&root, None),
        Some("fmu") => fmu(&root, &mut cargo(), "release", &["-p", "ridelab-fmu"]).map(|p| eprintln!("xtask: built {}", p.display())),
        Some("features") => check_shared_features(),
        Some("test") => test(&root, &args[1..]),
        Some("wheel") => {
            let job = start_venv(root.as_path(), PYTHON_TOOLS, PYTHON_PACKAGES, true)?;
            let maturin = finish_install("maturin", venv_bin(&root, PYTHON_TOOLS, "maturin"), job)?;
            let wheel = build_wheel(&root, &maturin, &cargo(), "release")?;
            eprintln!("xtask: built {}; install it with `pip install {}`", wheel.display(), wheel.display());
            Ok(())
        }
        _ => Err(
            "usage: cargo xtask serve [--release] [--bind ADDR] [--db PATH] | cargo xtask test | cargo xtask wasm | cargo xtask wheel | cargo xtask fmu | cargo xtask features"
                .into(),
        ),
    }
}

/// The workspace as every test-profile build selects it, so that they all resolve features
/// alike and share their artifacts. Not the Python extension (no Rust tests; its own build, by
/// maturin with its interpreter settings, would otherwise rebuild pyo3 for both), nor this
/// helper: in the workspace's build its dependencies (wasm-bindgen's CLI support, walrus,
/// wasmparser, gimli, zip; serde, serde_json and syn with other features) would resolve
/// differently from `cargo xtask`'s own build and compile a second time (23 of its 51 crates,
/// about 45 s of CPU on a fresh clone). It is linted and tested by itself
/// ([`test_the_helper`]), which reuses `cargo xtask`'s build. Nor the benchmarks' crate
/// (wasm-core/bench): criterion and its dependencies would be compiled for benches no test
/// builds.
const WORKSPACE: &[&str] =
    &["--workspace", "--exclude", "ridelab-python", "--exclude", "xtask", "--exclude", "ridelab-bench"];

/// Build the app and serve it. The builds are the test command's own (the same profile, flags
/// and lint wrapper: clippy's warnings are errors here too), so that after `cargo xtask test`
/// nothing is built again and the server starts within seconds: the dev profile, whose model
/// crates are optimised as the release's (the browser's WASM is the release build either way).
/// `--release`: the server in the release profile instead (the benchmarks' build).
fn serve(root: &Path, release: bool, options: &[String]) -> Result<()> {
    let clippy = clippy_driver()?;
    wasm(root, Some(&clippy))?;
    let mut build = cargo();
    if release {
        build.args(["build", "--release", "-p", "ridelab-server", "--bin", "ridelab"]);
    } else {
        // The test build's selection (a narrower one would resolve features anew and rebuild).
        linted(&mut build, &clippy).arg("build").args(WORKSPACE).arg("--bins");
    }
    run(&mut build)?;
    let bin = root.join("target").join(if release { "release" } else { "debug" }).join("ridelab");
    run(Command::new(bin).arg("serve").args(options))
}

/// Whether `--release` was asked for, and the server's options, from `cargo xtask serve
/// [--release] [--] OPTIONS`: `--release` anywhere before a `--` is the xtask's; a leading `--`
/// (the README's form, `cargo xtask serve -- --bind 127.0.0.1:9000`) is dropped, not passed on.
fn serve_args(args: &[String]) -> (bool, Vec<String>) {
    let end = args.iter().position(|a| a == "--").unwrap_or(args.len());
    let release = args[..end].iter().any(|a| a == "--release");
    let mut options: Vec<String> = args[..end].iter().filter(|a| *a != "--release").cloned().collect();
    options.extend(args.iter().skip(end + 1).cloned());
    (release, options)
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("xtask: running {cmd:?}");
    let (wall, cpu) = (std::time::Instant::now(), children_cpu_s());
    let status = cmd.status().map_err(|e| format!("{cmd:?}: {e}"))?;
    let first = cmd.get_args().next().map(|a| format!(" {}", a.to_string_lossy())).unwrap_or_default();
    report_cost(&format!("{}{first}", cmd.get_program().to_string_lossy()), wall, cpu);
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed with {status}"))
    }
}

/// CPU time (user + system, s) of this process's finished and waited-for children, from
/// /proc/self/stat (Linux; clock ticks at the usual 100 Hz). None elsewhere.
fn children_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces, inside parentheses): cutime and
    // cstime are the stat's 16th and 17th, the 14th and 15th after ")".
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(13)?.parse::<f64>().ok()? + f.get(14)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Print a step's wall time and its children's CPU time (the test command's cost, by step:
/// docs/performance.md keeps a fresh run under 12 minutes of CPU).
fn report_cost(what: &str, wall: std::time::Instant, cpu_before: Option<f64>) {
    let cpu = match (cpu_before, children_cpu_s()) {
        (Some(a), Some(b)) => format!(", {:.1} s CPU", b - a),
        _ => String::new(),
    };
    eprintln!("xtask: {what} took {:.1} s{cpu}", wall.elapsed().as_secs_f64());
}

/// The wasm-bindgen version Cargo.lock resolved.
#[cfg(test)]
fn wasm_bindgen_version(root: &Path) -> Result<String> {
    let lock = std::fs::read_to_string(root.join("Cargo.lock")).map_err(|e| format!("Cargo.lock: {e}"))?;
    let mut lines = lock.lines();
    while let Some(l) = lines.next() {
        if l.trim() == "name = \"wasm-bindgen\"" {
            if let Some(v) = lines.next() {
                if let Some(ver) = v.trim().strip_prefix("version = \"") {
                    return Ok(ver.trim_end_matches('"').to_string());
                }
            }
        }
    }
    Err("wasm-bindgen not found in Cargo.lock".into())
}

fn ensure_wasm_target() -> Result<()> {
    let out = Command::new("rustup").args(["target", "list", "--installed"]).output();
    if let Ok(o) = out {
        if String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == "wasm32-unknown-unknown") {
            return Ok(());
        }
    }
    run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))
}

/// Build the browser bindings (wasm-core/browser) into web/pkg: the wasm32 build in the `web` profile, then
/// wasm-bindgen's JS glue, generated in-process by `wasm-bindgen-cli-support` (pinned with `=`
/// to the wasm-bindgen in Cargo.lock, which a test checks; no CLI to install). With `lint`,
/// the build goes through clippy ([`linted`]).
fn wasm(root: &Path, lint: Option<&Path>) -> Result<()> {
    ensure_wasm_target()?;
    let mut build = cargo();
    build.args(["rustc", "--profile", "web", "-p", "ridelab-browser", "--lib", "--target", "wasm32-unknown-unknown"]);
    build.args(["--crate-type", "cdylib"]);
    if let Some(driver) = lint {
        linted(&mut build, driver);
    }
    run(&mut build)?;
    let wasm = root.join("target/wasm32-unknown-unknown/web/ridelab_browser.wasm");
    let out = root.join("web").join("pkg");
    eprintln!("xtask: wasm-bindgen {} → {}", wasm.display(), out.display());
    // A module renamed leaves its old glue behind otherwise, which the page would not load.
    if out.exists() {
        std::fs::remove_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    wasm_bindgen_cli_support::Bindgen::new()
        .input_path(&wasm)
        .web(true)
        .map_err(|e| format!("wasm-bindgen: {e:#}"))?
        .typescript(false)
        // As the CLI does: `init()` without an argument loads the .wasm beside the .js.
        .omit_default_module_path(false)
        .generate(&out)
        .map_err(|e| format!("wasm-bindgen {}: {e:#}", wasm.display()))?;
    eprintln!("xtask: web/pkg ready");
    Ok(())
}

fn ensure_browsers() -> Result<()> {
    let wanted = [
        ("chromium", "/usr/bin/chromium"),
        ("chromium-driver", "/usr/bin/chromedriver"),
        ("firefox-esr", "/usr/bin/firefox-esr"),
    ];
    let missing: Vec<&str> = wanted.iter().filter(|(_, bin)| !Path::new(bin).exists()).map(|(pkg, _)| *pkg).collect();
    if missing.is_empty() {
        return Ok(());
    }
    eprintln!("xtask: installing {} (Debian packages)", missing.join(", "));
    run(Command::new("apt-get").args(["update", "-qq"]))?;
    run(Command::new("apt-get")
        .args(["install", "-y", "-qq", "--no-install-recommends"])
        .args(&missing)
        .env("DEBIAN_FRONTEND", "noninteractive"))
}

/// Mozilla's geckodriver (WebDriver for Firefox), pinned and built from crates.io with its own
/// lockfile. Debian has no package for it.
const GECKODRIVER: &str = "0.37.1";

fn geckodriver_bin(root: &Path) -> PathBuf {
    root.join("target/tools").join(format!("geckodriver-{GECKODRIVER}")).join("bin/geckodriver")
}

/// Start building geckodriver in the background (it takes a few minutes on two cores; the
/// other builds leave a core idle much of the time), logging to target/tools. None if built.
fn start_geckodriver(root: &Path) -> Result<Option<(std::process::Child, PathBuf)>> {
    if geckodriver_bin(root).exists() {
        return Ok(None);
    }
    let tools = root.join("target/tools");
    std::fs::create_dir_all(&tools).map_err(|e| e.to_string())?;
    let log = tools.join("geckodriver-install.log");
    let out = std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    let mut cmd = cargo();
    // `--debug`, like the wasm-bindgen CLI: half the build time, and a WebDriver proxy's own
    // speed does not matter.
    // No debug info either: about an eighth less CPU (measured on the wasm-bindgen CLI).
    cmd.args(["install", "geckodriver", "--version", &format!("={GECKODRIVER}"), "--locked", "--debug", "--root"])
        .arg(tools.join(format!("geckodriver-{GECKODRIVER}")))
        .env("CARGO_PROFILE_DEV_DEBUG", "false")
        // A one-off build: incremental compilation's bookkeeping is pure cost.
        .env("CARGO_INCREMENTAL", "0")
        .stdout(out)
        .stderr(err);
    eprintln!("xtask: building geckodriver {GECKODRIVER} in the background (log: {})", log.display());
    let child = cmd.spawn().map_err(|e| format!("{cmd:?}: {e}"))?;
    Ok(Some((child, log)))
}

fn finish_geckodriver(root: &Path, job: Option<(std::process::Child, PathBuf)>) -> Result<PathBuf> {
    if let Some((mut child, log)) = job {
        let (wall, cpu) = (std::time::Instant::now(), children_cpu_s());
        let status = child.wait().map_err(|e| e.to_string())?;
        // The build's whole CPU time lands with the wait; the wall time is only the wait's.
        report_cost("the geckodriver build (waited for)", wall, cpu);
        if !status.success() {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(30).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            return Err(format!("building geckodriver failed ({status}):\n{}", tail.join("\n")));
        }
    }
    Ok(geckodriver_bin(root))
}

/// Schemathesis (the property-based API tester), pinned, in a virtualenv under target/tools.
const SCHEMATHESIS: &str = "schemathesis-4.32.5";
const SCHEMATHESIS_PACKAGES: &[&str] = &["schemathesis==4.32.5"];
/// What builds and tests the Python package and its Ray extra (ray, pandas), pinned, in another
/// virtualenv.
const PYTHON_TOOLS: &str = "python-tools-2";
const PYTHON_PACKAGES: &[&str] = &["maturin==1.9.6", "numpy==2.4.6", "pytest==9.2.0", "ray==2.61.0", "pandas==2.3.3"];

/// The client generators a harness author runs on the served OpenAPI document, pinned: the
/// Python client's generator (its virtualenv's httpx and attrs run the generated client), and
/// from npm the TypeScript types' generator with the compiler that checks their use.
const OPENAPI_CLIENTS: &str = "openapi-clients-1";
const OPENAPI_CLIENTS_PACKAGES: &[&str] = &["openapi-python-client==0.29.1"];
/// FMPy, which checks the FMU (its own venv: the ridelab test wheel is installed into it too,
/// for the example's FMU run).
const FMPY: &str = "fmpy-1";
const FMPY_PACKAGES: &[&str] = &["fmpy==0.3.32", "numpy==2.4.6"];
const NODE_TOOLS: &str = "node-tools-1";
const NODE_PACKAGES: &[&str] = &["openapi-typescript@7.13.0", "typescript@5.9.3"];

/// A background install into target/tools/`name`: None if its marker of a finished install
/// is there; else `script(dir, marker)` run by sh, logging to target/tools/`name`-install.log.
type Install = Option<(std::process::Child, PathBuf)>;

fn start_install(root: &Path, name: &str, what: &str, script: impl Fn(&Path, &Path) -> String) -> Result<Install> {
    let tools = root.join("target/tools");
    let dir = tools.join(name);
    let done = dir.join("installed");
    if done.exists() {
        return Ok(None);
    }
    std::fs::create_dir_all(&tools).map_err(|e| e.to_string())?;
    let log = tools.join(format!("{name}-install.log"));
    let out = std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    eprintln!("xtask: installing {what} in the background (log: {})", log.display());
    let child = Command::new("sh")
        .args(["-c", &script(&dir, &done)])
        .stdout(out)
        .stderr(err)
        .spawn()
        .map_err(|e| format!("sh: {e}"))?;
    Ok(Some((child, log)))
}

/// Start installing `packages` from npm into target/tools/`name` in the background.
fn start_npm(root: &Path, name: &str, packages: &[&str]) -> Result<Install> {
    start_install(root, name, &format!("{} from npm", packages.join(", ")), |dir, done| {
        format!(
            "mkdir -p '{d}' && npm install --prefix '{d}' --no-audit --no-fund --loglevel=error {} && touch '{m}'",
            packages.join(" "),
            d = dir.display(),
            m = done.display()
        )
    })
}

/// Install `wheel` into the virtualenv `venv` under target/tools, replacing the one there, with
/// the machine's pip (most of the virtualenvs have none: [`start_venv`]).
fn pip_install(root: &Path, venv: &str, wheel: &Path) -> Result<()> {
    run(Command::new("python3")
        .args(["-m", "pip", "--python"])
        .arg(venv_bin(root, venv, "python"))
        .args(["install", "--quiet", "--force-reinstall", "--no-deps", "--disable-pip-version-check"])
        .arg(wheel))
}

/// A program in one of the virtualenvs under target/tools.
fn venv_bin(root: &Path, venv: &str, bin: &str) -> PathBuf {
    root.join("target/tools").join(venv).join("bin").join(bin)
}

/// Start creating the virtualenv `name` under target/tools with `packages` in the background
/// (mostly download time). The machine's pip installs into it (`--python`); the virtualenv has
/// a pip of its own only where a test runs one (`with_pip`: the Python package's tests run the
/// README's install lines), since ensurepip's install of it takes about 4.5 s of CPU.
fn start_venv(root: &Path, name: &str, packages: &[&str], with_pip: bool) -> Result<Install> {
    let list: Vec<String> = packages.iter().map(|p| format!("'{p}'")).collect();
    let pip = if with_pip { "" } else { " --without-pip" };
    start_install(root, name, &packages.join(", "), |venv, done| {
        format!(
            "python3 -m venv{pip} '{v}' && python3 -m pip --python '{v}/bin/python' install --quiet --no-compile --disable-pip-version-check {} && touch '{d}'",
            list.join(" "),
            v = venv.display(),
            d = done.display()
        )
    })
}

/// Wait for a background install; its binary, or the log's tail on failure.
fn finish_install(what: &str, bin: PathBuf, job: Install) -> Result<PathBuf> {
    if let Some((mut child, log)) = job {
        let (wall, cpu) = (std::time::Instant::now(), children_cpu_s());
        let status = child.wait().map_err(|e| e.to_string())?;
        report_cost(&format!("installing {what} (waited for)"), wall, cpu);
        if !status.success() || !bin.exists() {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(30).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            return Err(format!("installing {what} failed ({status}):\n{}", tail.join("\n")));
        }
    }
    Ok(bin)
}

/// clippy-driver beside the toolchain's cargo, adding the clippy component if it is missing.
fn clippy_driver() -> Result<PathBuf> {
    let cargo = PathBuf::from(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    let find = || cargo.parent().map(|d| d.join("clippy-driver")).filter(|p| p.exists());
    if let Some(p) = find() {
        return Ok(p);
    }
    run(Command::new("rustup").args(["component", "add", "clippy"]))?;
    find().ok_or_else(|| format!("no clippy-driver beside {} after `rustup component add clippy`", cargo.display()))
}

/// Lint while building, with warnings as errors: clippy-driver wraps rustc for the workspace's
/// own crates (what `cargo clippy` does, through the same two variables), so the test build
/// itself is the clippy run, with no second build of anything. Dependencies build as usual.
/// Without incremental compilation: a fresh build (CI's) spends a fifth more CPU writing an
/// incremental cache it never reads (the opt-level-2 core: 89.8 s against 70.7 s of CPU).
fn linted<'a>(cmd: &'a mut Command, driver: &Path) -> &'a mut Command {
    cmd.env("RUSTC_WORKSPACE_WRAPPER", driver)
        .env("CLIPPY_ARGS", "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__")
        .env("CARGO_INCREMENTAL", "0")
}

/// Every test: native workspace tests, the API fuzz test, browser end-to-end (which also hold
/// the shipped WASM to the native model).
fn test(root: &Path, extra: &[String]) -> Result<()> {
    // Formatting first: it takes a second and fails fast.
    let has_fmt = Command::new("cargo").args(["fmt", "--version"]).output().is_ok_and(|o| o.status.success());
    if !has_fmt {
        run(Command::new("rustup").args(["component", "add", "rustfmt"]))?;
    }
    run(cargo().args(["fmt", "--all", "--check"]))?;
    // Also fast, and a gap would cost minutes of building later.
    check_shared_features()?;
    let clippy = clippy_driver()?;
    test_the_helper(&clippy)?;
    let gecko = start_geckodriver(root)?;
    let fuzz = start_venv(root, SCHEMATHESIS, SCHEMATHESIS_PACKAGES, false)?;
    let python = start_venv(root, PYTHON_TOOLS, PYTHON_PACKAGES, true)?;
    let generators = start_venv(root, OPENAPI_CLIENTS, OPENAPI_CLIENTS_PACKAGES, false)?;
    let node_tools = start_npm(root, NODE_TOOLS, NODE_PACKAGES)?;
    let fmpy = start_venv(root, FMPY, FMPY_PACKAGES, false)?;
    // The browser build first (linted for wasm32): the end-to-end tests load web/pkg.
    wasm(root, Some(&clippy))?;
    // The page's pure modules and the WASM's formatters, without a browser (Node.js's test
    // runner; the formatters' test loads web/pkg).
    run(Command::new("node").args(["--test", "web/test/"]))
        .map_err(|e| format!("{e} (the page's unit tests need Node.js 18 or newer on PATH)"))?;
    ensure_browsers()?;
    // Native tests (unit, integration, server), every workspace target linted as it builds:
    // output goes straight to the log.
    // Libraries, binaries and tests; not the examples (profilers' workloads, the hand tuner, the
    // optimiser comparison, the load tool: built when run) nor doc tests (there are none).
    let mut native = cargo();
    linted(&mut native, &clippy).arg("test").args(WORKSPACE).args(["--lib", "--bins", "--tests"]).args(extra);
    run(&mut native)?;
    // The tests plain `cargo test` ignores: browser end-to-end (Chromium and Firefox) and the
    // API fuzz test (schemathesis). Same packages, flags and wrapper as above, so nothing is
    // rebuilt.
    let geckodriver = finish_geckodriver(root, gecko)?;
    let schemathesis = finish_install("schemathesis", venv_bin(root, SCHEMATHESIS, "schemathesis"), fuzz)?;
    let python_client =
        finish_install("openapi-python-client", venv_bin(root, OPENAPI_CLIENTS, "openapi-python-client"), generators)?;
    let node_bin = root.join("target/tools").join(NODE_TOOLS).join("node_modules/.bin");
    finish_install("openapi-typescript and typescript", node_bin.join("tsc"), node_tools)?;
    run(linted(&mut cargo(), &clippy)
        .env("RIDELAB_GECKODRIVER", &geckodriver)
        .env("RIDELAB_SCHEMATHESIS", &schemathesis)
        .env("RIDELAB_OPENAPI_PYTHON_CLIENT", &python_client)
        .env("RIDELAB_NODE_TOOLS", &node_bin)
        .arg("test")
        .args(WORKSPACE)
        .args(["--test", "e2e", "--test", "api"])
        .args(extra)
        .args(["--", "--ignored", "--skip", "benchmark"]))?;
    // The Python package: its wheel built (linted, in the test build's profile, so the core is
    // not rebuilt), installed in the tools' virtualenv, and its pytest tests run against the
    // CLI the native tests built.
    let maturin = finish_install("maturin", venv_bin(root, PYTHON_TOOLS, "maturin"), python)?;
    let wheel = build_wheel(root, &maturin, linted(&mut cargo(), &clippy), "dev")?;
    pip_install(root, PYTHON_TOOLS, &wheel)?;
    run(Command::new(venv_bin(root, PYTHON_TOOLS, "python"))
        .env("RIDELAB_BIN", root.join("target/debug/ridelab"))
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "python/tests"]))?;
    // The FMU, in the test build's profile (its core already built), checked by FMPy with the
    // ridelab wheel beside it for the example.
    let fmu_path = fmu(root, linted(&mut cargo(), &clippy), "dev", WORKSPACE)?;
    let fmpy_python = finish_install("fmpy", venv_bin(root, FMPY, "python"), fmpy)?;
    pip_install(root, FMPY, &wheel)?;
    run(linted(&mut cargo(), &clippy)
        .env("RIDELAB_FMU", &fmu_path)
        .env("RIDELAB_FMPY_PYTHON", &fmpy_python)
        .env("RIDELAB_BIN", root.join("target/debug/ridelab"))
        .arg("test")
        .args(WORKSPACE)
        .args(["--test", "fmu"])
        .args(extra)
        .args(["--", "--ignored"]))?;
    eprintln!("xtask: all tests passed; screenshots in target/test-output/");
    Ok(())
}

/// This helper's own lint and tests: `-p xtask` resolves features as `cargo xtask` did when it
/// built this program, so only the helper's own crate compiles (a second or two).
fn test_the_helper(clippy: &Path) -> Result<()> {
    run(linted(&mut cargo(), clippy).args(["test", "--quiet", "-p", "xtask"]))
}

/// Build the FMI 3.0 co-simulation FMU (wasm-core/fmu) in `profile` into target/fmu/ridelab.fmu:
/// its modelDescription.xml (printed by the crate's own table, so that it cannot disagree with
/// the library) and the shared library as binaries/x86_64-linux/ridelab.so. `cmd` carries the
/// cargo environment to build with (the tests' lint wrapper), `selection` the packages (the
/// tests' whole workspace, whose features Cargo resolves as the test build's, so that nothing
/// is compiled again: see [`check_shared_features`]; `-p ridelab-fmu` alone would resolve them
/// anew). The archive's path.
fn fmu(root: &Path, cmd: &mut Command, profile: &str, selection: &[&str]) -> Result<PathBuf> {
    use std::io::Write;
    let dir = if profile == "dev" { "debug" } else { profile };
    run(cmd.args(["build", "--profile", profile]).args(selection).args(["--lib", "--bins"]))?;
    let bin = root.join("target").join(dir);
    let description = Command::new(bin.join("ridelab-fmu-description"))
        .output()
        .map_err(|e| format!("the FMU's description: {e}"))?;
    if !description.status.success() {
        return Err(format!("the FMU's description failed: {}", String::from_utf8_lossy(&description.stderr)));
    }
    let library = std::fs::read(bin.join("libridelab_fmu.so")).map_err(|e| format!("libridelab_fmu.so: {e}"))?;
    let out = root.join("target/fmu");
    std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
    let path = out.join("ridelab.fmu");
    let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let add = |zip: &mut zip::ZipWriter<std::fs::File>, name: &str, bytes: &[u8]| -> Result<()> {
        zip.start_file(name, options).map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(bytes).map_err(|e| format!("{name}: {e}"))
    };
    add(&mut zip, "modelDescription.xml", &description.stdout)?;
    add(&mut zip, "binaries/x86_64-linux/ridelab.so", &library)?;
    zip.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Each crate with its enabled features, as Cargo resolves them for a selection of packages
/// (`cargo tree`, which resolves like a build of that selection: nothing is built).
fn resolved_features(selection: &[&str], edges: &str) -> Result<std::collections::BTreeSet<String>> {
    let out = cargo()
        .arg("tree")
        .args(selection)
        .args(["-e", edges, "--prefix", "none", "-f", "{p} {f}"])
        .output()
        .map_err(|e| format!("cargo tree: {e}"))?;
    if !out.status.success() {
        return Err(format!("cargo tree {selection:?}: {}", String::from_utf8_lossy(&out.stderr)));
    }
    // `(*)` marks a subtree already printed; a workspace member's line carries its path.
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.trim_end_matches(" (*)").to_string())
        .filter(|l| !l.is_empty())
        .collect())
}

/// The crates a build of `selection` (resolved over `edges`) shares with the test build but
/// would build with other features, i.e. compile a second time: each with the test build's
/// features beside it.
fn features_apart(selection: &[&str], edges: &str) -> Result<Vec<String>> {
    let tests = resolved_features(WORKSPACE, "normal,build,dev")?;
    let other = resolved_features(selection, edges)?;
    let name = |l: &String| l.split(' ').take(2).collect::<Vec<_>>().join(" ");
    let shared: std::collections::BTreeSet<String> = tests.iter().map(name).collect();
    Ok(other
        .iter()
        .filter(|l| shared.contains(&name(l)) && !tests.contains(*l))
        .map(|l| {
            let there: Vec<&str> = tests.iter().filter(|t| name(t) == name(l)).map(|t| t.as_str()).collect();
            format!("  {l}   (test build: {})", there.join(" | "))
        })
        .collect())
}

/// The builds after the test build (the wheel's, by maturin, of one package; the FMU's and
/// `cargo xtask serve`'s, of the workspace's libraries and binaries without dev-dependencies)
/// must share its artifacts. `python/workspace-hack` and the `[dependencies]` of
/// tests/Cargo.toml exist to keep them alike; `cargo xtask test` runs this check first, so a
/// dependency change that reopens a gap fails with the names of what to add there instead of
/// quietly costing a fresh test run a minute or more.
fn check_shared_features() -> Result<()> {
    let mut gaps = Vec::new();
    let wheel = features_apart(&["-p", "ridelab-python"], "normal,build")?;
    if !wheel.is_empty() {
        gaps.push(format!("the wheel's build (add them to python/workspace-hack/Cargo.toml):\n{}", wheel.join("\n")));
    }
    let bins = features_apart(WORKSPACE, "normal,build")?;
    if !bins.is_empty() {
        gaps.push(format!(
            "the binaries' build (add them to the [dependencies] of tests/Cargo.toml):\n{}",
            bins.join("\n")
        ));
    }
    if gaps.is_empty() {
        eprintln!("xtask: the wheel's, the FMU's and the server's builds share every crate with the test build");
        return Ok(());
    }
    Err(format!(
        "these builds would compile crates again with other features than the test build's:\n{}",
        gaps.join("\n")
    ))
}

/// Build the Python package's wheel (abi3) with maturin in `profile`; the wheel's path. The
/// release wheel (`cargo xtask wheel`, the README's) goes to target/wheels/release, the test
/// build's (the dev profile: the tests' core, a few times slower) to target/wheels/test, so
/// neither replaces the other. `env` carries the cargo environment to build with (its
/// program is unused).
fn build_wheel(root: &Path, maturin: &Path, env: &Command, profile: &str) -> Result<PathBuf> {
    let out = root.join("target/wheels").join(if profile == "release" { "release" } else { "test" });
    let _ = std::fs::remove_dir_all(&out);
    let mut cmd = Command::new(maturin);
    for (k, v) in env.get_envs() {
        match v {
            Some(v) => cmd.env(k, v),
            None => cmd.env_remove(k),
        };
    }
    run(cmd.args(["build", "--quiet", "--profile", profile, "-m", "python/Cargo.toml", "-o"]).arg(&out))?;
    std::fs::read_dir(&out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or_else(|| format!("maturin left no wheel in {}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::serve_args;

    #[test]
    fn the_bindgen_support_crate_is_pinned_to_the_wasm_bindgen_in_cargo_lock() {
        // The glue's schema must match the library's: the pin in xtask/Cargo.toml (`=x.y.z`)
        // equals Cargo.lock's wasm-bindgen.
        let root = super::root();
        let manifest = std::fs::read_to_string(root.join("xtask/Cargo.toml")).unwrap();
        let pin = manifest
            .lines()
            .find_map(|l| l.strip_prefix("wasm-bindgen-cli-support = \"="))
            .map(|v| v.trim_end_matches('"'))
            .expect("xtask/Cargo.toml pins wasm-bindgen-cli-support with =");
        assert_eq!(pin, super::wasm_bindgen_version(&root).unwrap());
    }

    #[test]
    fn serve_takes_its_options_with_or_without_a_leading_double_dash() {
        let v = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let bind = v(&["--bind", "127.0.0.1:9000"]);
        assert_eq!(serve_args(&v(&["--", "--bind", "127.0.0.1:9000"])), (false, bind.clone()));
        assert_eq!(serve_args(&v(&["--bind", "127.0.0.1:9000"])), (false, bind.clone()));
        assert_eq!(serve_args(&v(&["--release", "--", "--bind", "127.0.0.1:9000"])), (true, bind.clone()));
        assert_eq!(serve_args(&v(&["--bind", "127.0.0.1:9000", "--release"])), (true, bind.clone()));
        // After `--`, everything is the server's.
        assert_eq!(serve_args(&v(&["--", "--release"])), (false, v(&["--release"])));
        assert_eq!(serve_args(&[]), (false, vec![]));
    }
}
