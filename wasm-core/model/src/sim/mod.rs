//! Whole runs of the model: [`run`] (one variant, its entry points and the loop),
//! [`ensemble`] (variants in lanes), [`batch`] (many variants in every mode, over the pool) and [`report`] (every mode of a scenario, with reductions,
//! measured fits and spectra, and the CSV).

pub mod batch;
pub mod ensemble;
pub mod report;
pub mod run;
pub mod stepping;

pub use batch::{run_batch, Outcome};
pub use ensemble::{run_ensemble, run_ensemble_with, ENSEMBLE_LANES};
pub use report::{
    assemble, check_spectra_hours, mode_parts, part_key, report, report_against, report_cancellable, report_csv,
    report_key, ModePart, Report, ReportOptions,
};
pub use run::{run, run_cancellable, run_with, ModeResult, Run, Sample, StaticState};
pub use stepping::{Commander, StepError, Stepper};
