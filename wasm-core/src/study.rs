//! The thesis's comparison (no control vs ARC vs PRC on cases 1 and 2) reproduced, as the
//! Markdown of docs/results.md. `ridelab results > docs/results.md` regenerates it; a test
//! checks that the committed file is current.

use crate::metrics::Metrics;
use crate::presets::{self, Gains};
use crate::scenario::Scenario;
use crate::sim::{run, Mode};
use std::fmt::Write;

/// One row: a controller variant on a case.
pub struct Row {
    pub case: &'static str,
    pub variant: &'static str,
    pub thesis: &'static str,
    pub none: Metrics,
    pub ctrl: Metrics,
}

impl Row {
    fn pct(&self, f: impl Fn(&Metrics) -> f64) -> f64 {
        100.0 * (f(&self.ctrl) / f(&self.none) - 1.0)
    }
    pub fn acc_rms(&self) -> f64 {
        self.pct(|m| m.cabin_acc_rms)
    }
    pub fn pl_rms(&self) -> f64 {
        self.pct(|m| m.pressure_load_rms)
    }
}

/// The filter-only controller (chapter 4): the preset's controller without the PD, with
/// symmetric lowering/raising gains and the filter re-tuned alone (examples/tune.rs --no-pd).
pub fn filter_only(s: &Scenario, loaded: bool) -> Scenario {
    let mut s = s.clone();
    s.arc.pd_enabled = false;
    s.arc.lowering_gain = 1.0;
    if loaded {
        s.arc.filter_tau = 0.0028;
        s.arc.filter_gain = 3.8e-7;
        s.arc.raising_gain = 0.94;
    } else {
        s.arc.filter_tau = 0.005;
        s.arc.filter_gain = 5.6e-8;
        s.arc.raising_gain = 1.0;
    }
    s
}

/// The complete controller with a long T (1 s): with the empty bucket its gains are re-tuned
/// for that T (examples/tune.rs with RIDELAB_TUNE_T=1.0), since the presets' short-T gains let
/// the PD be locked out too long; the loaded presets' gains already work with it.
pub fn long_t(s: &Scenario, loaded: bool) -> Scenario {
    let mut s = s.clone();
    s.arc.period = LONG_T;
    if !loaded {
        Gains {
            filter_gain: 6.7e-8,
            filter_tau: 0.0067,
            raising_gain: 0.48,
            kp: 30.0,
            kd: 5.6,
            period: LONG_T,
            threshold: 1.9,
        }
        .apply(&mut s.arc);
    }
    s
}

/// The complete controller on the chapter-7 faster valve, its gains re-tuned for it with the
/// empty bucket (examples/tune.rs with ω_n = 125.66 rad/s); loaded, the presets' gains.
pub fn faster_valve(s: &Scenario, loaded: bool) -> Scenario {
    let mut s = s.clone();
    s.valve.natural_frequency = FAST_VALVE;
    if !loaded {
        Gains {
            filter_gain: 2.4e-7,
            filter_tau: 0.10,
            raising_gain: 0.97,
            kp: 50.0,
            kd: 1.33,
            period: 0.77,
            threshold: 0.76,
        }
        .apply(&mut s.arc);
    }
    s
}

/// Long and short T of the PD gate (thesis §5.3), s.
pub const LONG_T: f64 = 1.0;
pub const SHORT_T: f64 = 0.1;
/// The faster valve of chapter 7, rad/s.
pub const FAST_VALVE: f64 = 2.0 * std::f64::consts::PI * 20.0;

fn metrics(s: &Scenario, mode: Mode) -> Metrics {
    run(s, mode).map(|r| r.metrics).unwrap_or_else(|e| panic!("study run failed: {e}"))
}

/// Every row of the comparison, for the empty (`loaded = false`) or loaded bucket.
pub fn rows(loaded: bool) -> Vec<Row> {
    let cases: [(&'static str, Scenario, [&'static str; 5]); 2] = if loaded {
        [
            ("Case 1 loaded", presets::case1_loaded(), ["", "", "", "", ""]),
            ("Case 2 loaded", presets::case2_loaded(), ["", "", "", "", ""]),
        ]
    } else {
        [
            (
                "Case 1",
                presets::case1(),
                [
                    "−27 % / −50 % (sim.); −30 % (exp.)",
                    "−40 % (exp.)",
                    "−40 % (exp.)",
                    "−50 % (sim.), close to PRC",
                    "better than ARC",
                ],
            ),
            ("Case 2", presets::case2(), ["−25 % / −45 % (sim.)", "", "", "better than 2π·7 valve", "better than ARC"]),
        ]
    };
    let mut out = Vec::new();
    for (case, s, thesis) in cases {
        let none = metrics(&s, Mode::None);
        let long = long_t(&s, loaded);
        let mut short = s.clone();
        short.arc.period = SHORT_T;
        let fast = faster_valve(&s, loaded);
        let variants: [(&'static str, Scenario, Mode); 5] = [
            ("ARC, HP filter only", filter_only(&s, loaded), Mode::Arc),
            ("ARC + PD, long T (1.0 s)", long, Mode::Arc),
            ("ARC + PD, short T (0.1 s)", short, Mode::Arc),
            ("ARC + PD, faster valve (ω_n = 2π·20 rad/s)", fast, Mode::Arc),
            ("PRC (accumulator + orifice)", s.clone(), Mode::Prc),
        ];
        for ((variant, sc, mode), th) in variants.into_iter().zip(thesis) {
            out.push(Row { case, variant, thesis: th, none: none.clone(), ctrl: metrics(&sc, mode) });
        }
    }
    out
}

fn table(out: &mut String, rows: &[Row]) {
    writeln!(
        out,
        "| case | controller | cabin acc RMS | cabin acc p-p | p_L RMS | p_L p-p | a_w (Wk) | VDV | boom final dev | thesis (cabin / p_L) |"
    )
    .unwrap();
    writeln!(out, "|---|---|---:|---:|---:|---:|---:|---:|---:|---|").unwrap();
    let mut last = "";
    for r in rows {
        if r.case != last {
            let n = &r.none;
            writeln!(
                out,
                "| **{}** | no control (absolute) | {:.3} m/s² | {:.2} m/s² | {:.2} bar | {:.1} bar | {:.3} m/s² | {:.3} m/s^1.75 | {:+.2}° | |",
                r.case,
                n.cabin_acc_rms,
                n.cabin_acc_peak_to_peak,
                n.pressure_load_rms / 1e5,
                n.pressure_load_peak_to_peak / 1e5,
                n.iso_aw,
                n.iso_vdv,
                n.boom_angle_final_dev_deg
            )
            .unwrap();
            last = r.case;
        }
        writeln!(
            out,
            "| {} | {} | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {:+.2}° | {} |",
            r.case,
            r.variant,
            r.acc_rms(),
            r.pct(|m| m.cabin_acc_peak_to_peak),
            r.pl_rms(),
            r.pct(|m| m.pressure_load_peak_to_peak),
            r.pct(|m| m.iso_aw),
            r.pct(|m| m.iso_vdv),
            r.ctrl.boom_angle_final_dev_deg,
            r.thesis
        )
        .unwrap();
    }
}

/// One target of the ride-control issue and what we get.
struct Target {
    what: &'static str,
    got: String,
    met: bool,
}

fn find<'a>(rows: &'a [Row], case: &str, variant: &str) -> &'a Row {
    rows.iter().find(|r| r.case == case && r.variant.starts_with(variant)).expect("row")
}

/// docs/results.md.
pub fn results_markdown() -> String {
    let empty = rows(false);
    let loaded = rows(true);
    let mut out = String::new();
    writeln!(out, "# Results: no control vs ARC vs PRC\n").unwrap();
    writeln!(
        out,
        "Regenerate with `cargo run --release -p ridelab-server -- results > docs/results.md` \
         (a test fails when this file is not current). Model version `{}`.\n",
        crate::MODEL_VERSION
    )
    .unwrap();
    writeln!(
        out,
        "Each figure is the change of the metric against no control on the same scenario and road, over the \
         whole run (10 s, metrics at the 1 kHz plant rate; p_L RMS about its static value). Physics at its \
         defaults (docs/model.md); only controller gains were tuned (`examples/tune.rs`, a seeded random \
         search ranking cabin_acc_rms + 0.5·pressure_load_rms change with |boom final deviation| ≤ 0.4°). \
         The thesis column quotes its reported cabin-acceleration and load-pressure reductions (sim.: its \
         model, exp.: its machine).\n"
    )
    .unwrap();
    writeln!(out, "## Empty bucket (the thesis's cases 1 and 2; payload default 0 kg)\n").unwrap();
    table(&mut out, &empty);
    writeln!(out, "\n## Loaded bucket (4.5 t; presets case1_loaded, case2_loaded)\n").unwrap();
    writeln!(
        out,
        "Not in the thesis's table: the same bumps carrying the sheet's maximum payload, the duty ride \
         control is engaged for. The implement then weighs 7.6 t of the machine's 19.6 t.\n"
    )
    .unwrap();
    table(&mut out, &loaded);

    let c1f = find(&empty, "Case 1", "ARC, HP filter only");
    let c2f = find(&empty, "Case 2", "ARC, HP filter only");
    let c1pd = find(&empty, "Case 1", "ARC + PD, short T");
    let c1fast = find(&empty, "Case 1", "ARC + PD, faster valve");
    let c1prc = find(&empty, "Case 1", "PRC");
    let c2prc = find(&empty, "Case 2", "PRC");
    let targets = [
        Target {
            what: "case1, filter only: cabin_acc_rms ≤ −20 %, pressure_load_rms ≤ −35 %",
            got: format!("{:+.1} %, {:+.1} %", c1f.acc_rms(), c1f.pl_rms()),
            met: c1f.acc_rms() <= -20.0 && c1f.pl_rms() <= -35.0,
        },
        Target {
            what: "case1, with PD: cabin_acc_rms ≤ −30 % and abs(boom final dev) ≤ 0.5°",
            got: format!("{:+.1} %, {:+.2}°", c1pd.acc_rms(), c1pd.ctrl.boom_angle_final_dev_deg),
            met: c1pd.acc_rms() <= -30.0 && c1pd.ctrl.boom_angle_final_dev_deg.abs() <= 0.5,
        },
        Target {
            what: "case2, filter only: cabin_acc_rms ≤ −20 %, pressure_load_rms ≤ −35 %",
            got: format!("{:+.1} %, {:+.1} %", c2f.acc_rms(), c2f.pl_rms()),
            met: c2f.acc_rms() <= -20.0 && c2f.pl_rms() <= -35.0,
        },
        Target {
            what: "PRC: cabin_acc_rms ≤ −25 % on case1 and case2",
            got: format!("{:+.1} %, {:+.1} %", c1prc.acc_rms(), c2prc.acc_rms()),
            met: c1prc.acc_rms() <= -25.0 && c2prc.acc_rms() <= -25.0,
        },
        Target {
            what: "faster valve (ω_n = 2π·20), case1 with PD: cabin_acc_rms ≤ −40 %",
            got: format!("{:+.1} %", c1fast.acc_rms()),
            met: c1fast.acc_rms() <= -40.0,
        },
    ];
    writeln!(out, "\n## Targets (empty bucket, default physics)\n").unwrap();
    writeln!(out, "| target | ours | met |\n|---|---|---|").unwrap();
    for t in &targets {
        writeln!(out, "| {} | {} | {} |", t.what, t.got, if t.met { "yes" } else { "**no**" }).unwrap();
    }
    let modes = crate::design::locked_boom_modes(&presets::case1()).expect("modes");
    let s1 = presets::case1();
    let m_impl = s1.vehicle.implement_mass + s1.cylinder.count as f64 * s1.cylinder.piston_mass;
    let m_all = m_impl + s1.vehicle.chassis_mass;
    let l1prc = find(&loaded, "Case 1 loaded", "PRC");
    let l1pd = find(&loaded, "Case 1 loaded", "ARC + PD, short T");
    let l1long = find(&loaded, "Case 1 loaded", "ARC + PD, long T");
    writeln!(
        out,
        "\n### Why the cabin targets are missed with an empty bucket\n\n\
         With the sheet's defaults the cab responds mostly to the chassis bouncing and pitching on its tires \
         (locked-boom modes at {:.2} and {:.2} Hz), and the empty implement is only {:.1} t of {:.1} t. The \
         largest cab accelerations follow the *rear* axle's hit (the cab sits {:.1} m ahead of the rear axle, \
         {:.1} m behind the boom pivot), and neither controller can do much against it: the boom's reaction \
         on the chassis is small next to the tire forces. Both do what the thesis says about the load \
         pressure (p_L RMS {:+.1} % with the filter, {:+.1} % with PRC on case 1), so the hydraulics and \
         the controllers behave; it is the cab that the boom cannot steady. The valve's 200 L/min also \
         limits what ARC can do: moving the boom fast enough to cancel a 2.5 Hz chassis oscillation needs \
         about three times that flow.\n\n\
         With a full bucket the implement becomes a large reaction mass and the same controllers give \
         cab reductions of the thesis's order: case 1 loaded, PRC {:+.1} %, ARC with PD {:+.1} % (short T) \
         and {:+.1} % (long T). The thesis does not say whether its bucket was loaded; the physics defaults \
         were not moved to meet the targets (guide: tune the controller, report the figures).\n",
        modes[1],
        modes[2],
        m_impl / 1000.0,
        m_all / 1000.0,
        s1.vehicle.cab_point[0] - s1.vehicle.rear_axle[0],
        s1.vehicle.boom_pivot[0] - s1.vehicle.cab_point[0],
        c1f.pl_rms(),
        c1prc.pl_rms(),
        l1prc.acc_rms(),
        l1pd.acc_rms(),
        l1long.acc_rms()
    )
    .unwrap();
    out
}
