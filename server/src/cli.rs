//! The command line: `ridelab run ...` and `ridelab serve ...`.

use clap::{Parser, Subcommand, ValueEnum};
use ridelab_model::modes::MODES;
use ridelab_model::{presets, Mode, ReportOptions, Scenario};
use std::io::Write;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(name = "ridelab", version, about = "Wheel loader ride-control simulator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scenario and print the report.
    Run(RunArgs),
    /// Serve the web app at / and the API under /api.
    Serve(crate::serve::ServeArgs),
    /// List the built-in presets.
    Presets,
    /// Print docs/results.md: the thesis's comparison reproduced.
    Results,
    /// Fit physics parameters to measured runs (least squares) and print the result as JSON.
    Calibrate(CalibrateArgs),
    /// Monte Carlo robustness: sample the uncertain physics, run every mode on each sample,
    /// print each metric's distribution and how often ARC beats no control and PRC.
    Robust(RobustArgs),
    /// Auto-tune the ride controller (CMA-ES, Pareto front over a scenario set) and print the
    /// result as JSON or a table of the front.
    Tune(TuneArgs),
}

#[derive(clap::Args, Debug)]
struct TuneArgs {
    /// Tuning spec (JSON, as POST /api/tunings takes): scenarios, tunables, objectives,
    /// constraints, vary, monte_carlo, max_evaluations, population, divisions, seed
    /// (docs/model.md §19).
    spec: PathBuf,
    /// Replace the spec's budget of candidate evaluations.
    #[arg(long)]
    max_evaluations: Option<usize>,
    /// Replace the spec's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Output: the result as JSON, or the front as a table (Markdown).
    #[arg(long, value_enum, default_value_t = RobustFormat::Json)]
    format: RobustFormat,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    json: JsonStyle,
}

#[derive(clap::Args, Debug)]
struct RobustArgs {
    /// The scenario with the gains to study.
    #[command(flatten)]
    source: SourceArgs,
    /// Samples.
    #[arg(long, default_value_t = 200)]
    samples: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// What varies (JSON: [{path, kind, ...}], docs/model.md §17); default: the machine's
    /// default uncertainty.
    #[arg(long, value_name = "FILE.json")]
    uncertain: Option<PathBuf>,
    /// Modes to run, comma-separated (default: every mode).
    #[arg(long, value_delimiter = ',', value_parser = mode_names(), default_values_t = Mode::DEFAULT.map(|m| m.name().to_string()))]
    modes: Vec<String>,
    /// Output: the report as JSON, or a table of the main metrics (Markdown).
    #[arg(long, value_enum, default_value_t = RobustFormat::Json)]
    format: RobustFormat,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    json: JsonStyle,
}

#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
enum RobustFormat {
    Json,
    Table,
}

#[derive(clap::Args, Debug)]
struct CalibrateArgs {
    /// Calibration spec (JSON): mode, parameters [{path, min, max, start?}], signals, max_evaluations,
    /// runs [{csv, set}] (docs/model.md §16).
    spec: PathBuf,
    /// A measured run's CSV file, added to the spec's runs (repeatable).
    #[arg(long = "measured", value_name = "FILE.csv")]
    measured: Vec<PathBuf>,
    /// The scenario the runs were recorded in.
    #[command(flatten)]
    source: SourceArgs,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    json: JsonStyle,
}

/// How JSON is printed: indented for a person at a terminal, one compact line for a program
/// (stdout piped or redirected: about 40 % smaller, as the API answers), or as asked.
#[derive(clap::Args, Debug, Clone, Copy)]
struct JsonStyle {
    /// JSON on one line, without indentation (the default when stdout is not a terminal).
    #[arg(long, conflicts_with = "pretty")]
    compact: bool,
    /// Indented JSON (the default at a terminal).
    #[arg(long)]
    pretty: bool,
}

impl JsonStyle {
    fn pretty(self) -> bool {
        use std::io::IsTerminal;
        self.pretty || (!self.compact && std::io::stdout().is_terminal())
    }
    fn write<T: serde::Serialize>(self, out: &mut dyn Write, value: &T) -> Result<(), CliError> {
        if self.pretty() {
            serde_json::to_writer_pretty(&mut *out, value).map_err(std::io::Error::other)?;
        } else {
            serde_json::to_writer(&mut *out, value).map_err(std::io::Error::other)?;
        }
        writeln!(out)?;
        Ok(())
    }
}

/// Where a command's scenario comes from: a preset, a file over it, dotted overrides.
#[derive(clap::Args, Debug)]
struct SourceArgs {
    /// Built-in preset to start from (`ridelab presets` lists them).
    #[arg(long, default_value = "case1")]
    preset: String,
    /// Scenario JSON file; its fields replace the preset's (missing ones keep the preset's).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override a field by dotted path, e.g. --set sim.dt=0.0005 (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

impl SourceArgs {
    fn resolve(&self) -> Result<Scenario, CliError> {
        let text = self.scenario.as_ref().map(read).transpose()?;
        resolve_scenario(&self.preset, text.as_deref(), &self.set)
    }
}

/// The modes' names, from the model's table (clap lists them in the help and refuses others).
fn mode_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(MODES.map(|m| m.name))
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// Modes to run, comma-separated (default: every mode).
    #[arg(long, value_delimiter = ',', value_parser = mode_names(), default_values_t = Mode::DEFAULT.map(|m| m.name().to_string()))]
    modes: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
    /// Leave the series out of the JSON report.
    #[arg(long)]
    no_series: bool,
    /// Keep every k-th output sample.
    #[arg(long, default_value_t = 1)]
    decimate: usize,
    /// A measured run (CSV): its speed and road define the run, and the report adds each
    /// mode's fit to it (`measured`: RMS error, correlation, peak timing per signal).
    #[arg(long, value_name = "FILE.csv")]
    measured: Option<PathBuf>,
    /// Add each mode's spectra and the ISO 2631-1 daily exposure for this daily ride time, h.
    #[arg(long, value_name = "HOURS")]
    spectra: Option<f64>,
    #[command(flatten)]
    json: JsonStyle,
}

#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
enum Format {
    Json,
    /// The series.
    Csv,
    /// The spectra (with --spectra): frequency, then each mode's PSDs and transmissibility.
    SpectraCsv,
}

/// What went wrong, with the process exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Scenario(#[from] ridelab_model::ScenarioError),
    #[error("run failed: {0}")]
    Run(#[from] ridelab_model::RunError),
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("server: {0}")]
    Serve(String),
    #[error("{0}")]
    Calibration(#[from] ridelab_analysis::calibrate::CalibrationError),
    #[error("{0}")]
    Tune(#[from] ridelab_tune::TuneError),
}

impl CliError {
    /// 2: bad usage or input; 3: the simulation failed; 1: anything else.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) | CliError::Scenario(_) => 2,
            CliError::Run(_) => 3,
            CliError::Calibration(_) => 2,
            CliError::Tune(ridelab_tune::TuneError::Invalid(_)) => 2,
            CliError::Tune(ridelab_tune::TuneError::Run(_)) => 3,
            CliError::Tune(_) => 1,
            CliError::Io(_) | CliError::Serve(_) => 1,
        }
    }
}

/// Resolve preset + file + overrides into a validated scenario ([`ridelab_model::resolve`]: the
/// file's fields over the preset, then the overrides).
pub fn resolve_scenario(preset: &str, file: Option<&str>, sets: &[String]) -> Result<Scenario, CliError> {
    let base = presets::preset(preset).ok_or_else(|| {
        CliError::Usage(format!(
            "unknown preset `{preset}`; known: {}",
            presets::PRESETS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
        ))
    })?;
    let patch: Option<serde_json::Value> = match file {
        Some(text) => Some(
            serde_json::from_str(text).map_err(|e| CliError::Usage(format!("scenario file is not valid JSON: {e}")))?,
        ),
        None => None,
    };
    let mut overrides = Vec::new();
    for kv in sets {
        let (k, v) = kv.split_once('=').ok_or_else(|| CliError::Usage(format!("--set `{kv}`: expected PATH=VALUE")))?;
        overrides.push((k.trim().to_string(), v.to_string()));
    }
    Ok(ridelab_model::resolve(&base, patch.as_ref(), &overrides).map_err(|e| e.prefixed("", ""))?)
}

/// Parse a modes list (the values of `--modes`, each possibly comma-separated).
pub fn parse_modes(list: &[String]) -> Result<Vec<Mode>, CliError> {
    let modes = Mode::parse_list(&list.join(",")).map_err(CliError::Usage)?;
    if modes.is_empty() {
        return Err(CliError::Usage("no mode given".into()));
    }
    Ok(modes)
}

/// Entry point: parse `args` (program name first) and write the output to `out`.
pub fn try_main(args: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                write!(out, "{e}")?;
                return Ok(());
            }
            return Err(CliError::Usage(e.to_string()));
        }
    };
    match cli.command {
        Command::Run(a) => {
            let mut scenario = a.source.resolve()?;
            let measured = match &a.measured {
                Some(p) => Some(
                    ridelab_model::measured::Measured::from_csv(&read(p)?)
                        .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?,
                ),
                None => None,
            };
            if let Some(m) = &measured {
                scenario = ridelab_analysis::calibrate::scenario_for(&scenario, m);
                ridelab_model::validate(&scenario)?;
            }
            let modes = parse_modes(&a.modes)?;
            if a.format == Format::SpectraCsv && a.spectra.is_none() {
                return Err(CliError::Usage("--format spectra-csv needs --spectra HOURS".into()));
            }
            let opts = ReportOptions::checked(!a.no_series || a.format == Format::Csv, a.decimate, a.spectra)
                .map_err(|e| CliError::Usage(format!("--{}: {}", e.path, e.rule)))?;
            let rep = ridelab_model::sim::report_against(&scenario, &modes, opts, measured.as_ref())?;
            // Implausible values ran, and are said (the report carries them too).
            for w in &rep.warnings {
                eprintln!("warning: {w}");
            }
            match a.format {
                Format::Json => a.json.write(out, &rep)?,
                Format::Csv => write_csv(out, &rep)?,
                Format::SpectraCsv => out.write_all(ridelab_model::spectrum::csv(&rep.spectra).as_bytes())?,
            }
            Ok(())
        }
        Command::Serve(a) => crate::serve::serve_blocking(a).map_err(CliError::Serve),
        Command::Results => {
            write!(out, "{}", ridelab_analysis::study::results_markdown())?;
            Ok(())
        }
        Command::Presets => {
            for p in presets::PRESETS.iter() {
                writeln!(out, "{:12} {}", p.name, p.description)?;
            }
            Ok(())
        }
        Command::Calibrate(a) => calibrate(a, out),
        Command::Robust(a) => robust(a, out),
        Command::Tune(a) => tune(a, out),
    }
}

fn robust(a: RobustArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use ridelab_analysis::robust::{study, RobustSpec, Uncertain};
    let base = a.source.resolve()?;
    let uncertain = match &a.uncertain {
        Some(p) => {
            let text = read(p)?;
            let de = &mut serde_json::Deserializer::from_str(&text);
            let list: Vec<Uncertain> = serde_path_to_error::deserialize(de)
                .map_err(|e| CliError::Usage(format!("{}: {}: {}", p.display(), e.path(), e.inner())))?;
            Some(list)
        }
        None => None,
    };
    let spec = RobustSpec { samples: a.samples, seed: a.seed, uncertain, modes: Some(parse_modes(&a.modes)?) };
    let quiet = a.quiet;
    let rep = study(&base, &spec, &|done, total| {
        if !quiet && (done % 10 == 0 || done == total) {
            eprint!("\rrobustness: sample {done:>6} of {total}   ");
        }
    })?;
    if !quiet {
        eprintln!();
    }
    match a.format {
        RobustFormat::Json => a.json.write(out, &rep)?,
        RobustFormat::Table => {
            writeln!(
                out,
                "{} samples, seed {}; uncertain: {}\n",
                rep.samples,
                rep.seed,
                rep.uncertain.iter().map(|u| u.path.as_str()).collect::<Vec<_>>().join(", ")
            )?;
            writeln!(out, "| mode | metric | p5 | median | p95 | max | failed |")?;
            writeln!(out, "|---|---|---:|---:|---:|---:|---:|")?;
            for (m, per) in &rep.metrics {
                for d in ridelab_model::metrics::METRICS.iter().filter(|d| d.card && d.reduce) {
                    if let Some(sp) = per.get(d.name) {
                        let f = |v: f64| format!("{:.3} {}", v * d.display_scale, d.display_unit);
                        writeln!(
                            out,
                            "| {} | {} | {} | {} | {} | {} | {} |",
                            m.label(),
                            d.label,
                            f(sp.p5),
                            f(sp.p50),
                            f(sp.p95),
                            f(sp.max),
                            rep.failed[m].0
                        )?;
                    }
                }
            }
            writeln!(out, "\n| metric | ARC beats no control | ARC beats PRC | PRC beats no control |")?;
            writeln!(out, "|---|---:|---:|---:|")?;
            let pc = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{:.0} %", 100.0 * x));
            for b in &rep.beats {
                writeln!(
                    out,
                    "| {} | {} | {} | {} |",
                    b.metric,
                    pc(b.arc_vs_none),
                    pc(b.arc_vs_prc),
                    pc(b.prc_vs_none)
                )?;
            }
        }
    }
    Ok(())
}

fn tune(a: TuneArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use ridelab_tune::{prepare, tune, TuneSpec};
    let text = read(&a.spec)?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    let mut spec: TuneSpec = serde_path_to_error::deserialize(de)
        .map_err(|e| CliError::Usage(format!("{}: {}: {}", a.spec.display(), e.path(), e.inner())))?;
    spec.max_evaluations = a.max_evaluations.unwrap_or(spec.max_evaluations);
    spec.seed = a.seed.unwrap_or(spec.seed);
    let problem = prepare(&spec)?;
    let quiet = a.quiet;
    if !quiet {
        eprintln!(
            "tuning {} over {} scenarios, {} scalarisations, at most {} evaluations",
            problem.tunables().iter().map(|t| t.path.as_str()).collect::<Vec<_>>().join(", "),
            problem.members().len(),
            problem.directions(),
            problem.max_evaluations()
        );
    }
    let started = std::time::Instant::now();
    let result = tune(
        &problem,
        &|p| {
            if !quiet {
                let done = p.evaluations as f64 / p.max_evaluations as f64;
                let bar: String = (0..30).map(|i| if (i as f64) < 30.0 * done { '#' } else { '.' }).collect();
                eprint!(
                    "\r[{bar}] {:>6}/{} evaluations, scalarisation {}/{}, front {} points   ",
                    p.evaluations,
                    p.max_evaluations,
                    p.direction,
                    p.directions,
                    p.front.len()
                );
            }
        },
        None,
    )?;
    if !quiet {
        let secs = started.elapsed().as_secs_f64();
        eprintln!(
            "\n{} evaluations in {secs:.1} s ({:.0} evaluations/s)",
            result.evaluations,
            result.evaluations as f64 / secs
        );
    }
    match a.format {
        RobustFormat::Json => a.json.write(out, &result)?,
        RobustFormat::Table => out.write_all(ridelab_tune::front_markdown(&result).as_bytes())?,
    }
    Ok(())
}

fn read(p: &PathBuf) -> Result<String, CliError> {
    std::fs::read_to_string(p).map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))
}

fn calibrate(a: CalibrateArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use ridelab_analysis::calibrate::{calibrate, CalibrationSpec, MeasuredRunSpec};
    let base = a.source.resolve()?;
    let spec_text = read(&a.spec)?;
    let de = &mut serde_json::Deserializer::from_str(&spec_text);
    let mut spec: CalibrationSpec = serde_path_to_error::deserialize(de)
        .map_err(|e| CliError::Usage(format!("{}: {}: {}", a.spec.display(), e.path(), e.inner())))?;
    for f in &a.measured {
        spec.runs.push(MeasuredRunSpec { csv: read(f)?, set: Default::default() });
    }
    let (runs, cal) = spec.prepare(&base)?;
    let quiet = a.quiet;
    let result = calibrate(&runs, &cal, &|p| {
        if !quiet {
            eprint!(
                "\rcalibrating: evaluation {:>4} of at most {}, cost {:.6e}   ",
                p.evaluations, p.max_evaluations, p.cost
            );
        }
    })?;
    if !quiet {
        eprintln!();
    }
    a.json.write(out, &result)
}

/// The report's series as one CSV table (see [`ridelab_model::sim::report_csv`]).
pub fn write_csv(out: &mut dyn Write, rep: &ridelab_model::Report) -> std::io::Result<()> {
    out.write_all(ridelab_model::sim::report_csv(rep).as_bytes())
}
