//! Built-in scenarios.

use crate::scenario::{ArcParams, Profile, RoadClass, Scenario};

/// A named built-in scenario.
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub build: fn() -> Scenario,
}

/// Every preset, in display order. Each description names its regime: whether the tires stay
/// on the ground (the thesis's bilateral-tire model could not leave it) or the wheels lift off.
pub const PRESETS: [Preset; 7] = [
    Preset {
        name: "case1",
        description: "Thesis case 1: 0.025 m x 0.9 m speed bump at 1st-gear max speed (7 km/h), empty bucket; the tires stay on the ground",
        build: case1,
    },
    Preset {
        name: "case2",
        description: "Thesis case 2: the same bump at 2nd-gear max speed (13 km/h), empty bucket; the tires stay on the ground",
        build: case2,
    },
    Preset {
        name: "severe_bump",
        description: "Severe bump: 0.10 m x 0.9 m at 7 km/h, empty bucket; the wheels leave the ground (each axle airborne for most of a second)",
        build: severe_bump,
    },
    Preset {
        name: "driveway",
        description: "Random ISO 8608 class C driveway at 10 km/h for 20 s, empty bucket",
        build: driveway,
    },
    Preset {
        name: "case1_loaded",
        description: "Duty case: case 1 carrying 4.5 t in the bucket (load and carry); the tires stay on the ground, the lightly loaded rear axle only just",
        build: case1_loaded,
    },
    Preset {
        name: "case2_loaded",
        description: "Duty case: case 2 carrying 4.5 t in the bucket; the lightly loaded rear wheels leave the ground briefly",
        build: case2_loaded,
    },
    Preset { name: "flat", description: "Flat road: the machine stands in static equilibrium", build: flat },
];

/// A change against no control that the thesis reports for one of its cases (its simulation
/// of the filter-only ARC), the figure the app shows beside ours.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ThesisFigure {
    pub preset: &'static str,
    pub mode: crate::modes::Mode,
    /// Cab vertical acceleration RMS change, %.
    pub cabin_acc_rms: f64,
    /// Load pressure p_L RMS change, %.
    pub pressure_load_rms: f64,
    /// What the figure is (the thesis's result table; docs/results.md gives every row).
    pub source: &'static str,
}

/// The thesis's headline figures: ARC with the high-pass filter alone on its two cases
/// (docs/results.md, column "thesis"); its PRC figures are qualitative ("better than ARC").
pub const THESIS: [ThesisFigure; 2] = [
    ThesisFigure {
        preset: "case1",
        mode: crate::modes::Mode::Arc,
        cabin_acc_rms: -27.0,
        pressure_load_rms: -50.0,
        source: "thesis, case 1, ARC filter only (simulation)",
    },
    ThesisFigure {
        preset: "case2",
        mode: crate::modes::Mode::Arc,
        cabin_acc_rms: -25.0,
        pressure_load_rms: -45.0,
        source: "thesis, case 2, ARC filter only (simulation)",
    },
];

/// Look a preset up by name.
pub fn preset(name: &str) -> Option<Scenario> {
    PRESETS.iter().find(|p| p.name == name).map(|p| (p.build)())
}

/// The seven controller gains the presets tune (the search space of examples/tune.rs); the
/// rest of the controller keeps its defaults. Tuned at model 2.0.0 by `RIDELAB_TUNE_W=0.2
/// cargo run --release -p ridelab-analysis --example tune` (docs/model.md §10.2), rounded to four
/// significant figures.
pub struct Gains {
    pub filter_gain: f64,
    pub filter_tau: f64,
    pub raising_gain: f64,
    pub kp: f64,
    pub kd: f64,
    pub period: f64,
    pub threshold: f64,
}

impl Gains {
    pub fn apply(&self, arc: &mut ArcParams) {
        arc.filter_gain = self.filter_gain;
        arc.filter_tau = self.filter_tau;
        arc.raising_gain = self.raising_gain;
        arc.kp = self.kp;
        arc.kd = self.kd;
        arc.period = self.period;
        arc.threshold = self.threshold;
    }
}

/// A preset's further controller variants for docs/results.md, each tuned on that preset by
/// examples/tune.rs (the preset's own controller is the complete one with the short T).
pub struct Variants {
    /// Chapter 4: the filter alone (PD off, lowering gain 1); kp, kd, period and threshold unused.
    pub filter_only: Gains,
    /// The complete controller with T = 1 s.
    pub long_t: Gains,
    /// The complete controller on the chapter-7 valve (ω_n = 2π·20 rad/s).
    pub faster_valve: Gains,
    /// The complete controller (short T) auto-tuned by `ridelab tune docs/tunings/<case>.json`
    /// (CMA-ES, docs/model.md §19): the least ISO a_w with p_L RMS and the boom's drift no worse
    /// than the preset's, under the 6 dB gain margin; rounded to four significant figures.
    pub auto_tuned: Option<Gains>,
}

/// The filter-only controller (chapter 4): PD off, symmetric lowering gain, the preset's
/// filter-only gains.
pub fn filter_only(s: &Scenario, v: &Variants) -> Scenario {
    let mut s = s.clone();
    v.filter_only.apply(&mut s.arc);
    s.arc.pd_enabled = false;
    s.arc.lowering_gain = 1.0;
    s
}

/// The tuned variants of a thesis or duty case (None for the other presets).
pub fn variants(name: &str) -> Option<Variants> {
    let g = |filter_gain, filter_tau, raising_gain, kp, kd, period, threshold| Gains {
        filter_gain,
        filter_tau,
        raising_gain,
        kp,
        kd,
        period,
        threshold,
    };
    let filter = |filter_gain, filter_tau, raising_gain| g(filter_gain, filter_tau, raising_gain, 0.0, 0.0, 0.1, 3.0);
    Some(match name {
        "case1" => Variants {
            filter_only: filter(1.479e-7, 0.001, 1.0),
            long_t: g(1.479e-7, 0.001, 1.0, 356.2, 0.1, 1.0, 0.189),
            faster_valve: g(6.225e-7, 0.4939, 0.984, 39.69, 5.64, 2.327, 0.152),
            auto_tuned: Some(g(1.589e-7, 0.001, 1.07, 22.43, 0.0, 0.06349, 0.8937)),
        },
        "case2" => Variants {
            filter_only: filter(1.475e-7, 0.001, 1.0),
            long_t: g(1.480e-7, 0.001, 1.0, 339.9, 0.833, 1.0, 0.186),
            faster_valve: g(5.993e-7, 0.4859, 1.0, 195.5, 0.084, 2.0, 0.047),
            auto_tuned: Some(g(1.625e-7, 0.001, 0.9461, 45.94, 28.14, 0.3064, 1.77)),
        },
        "case1_loaded" => Variants {
            filter_only: filter(1.542e-7, 0.001, 1.0),
            long_t: g(1.542e-7, 0.001, 1.0, 300.0, 0.107, 1.0, 0.34),
            faster_valve: g(6.827e-7, 0.4923, 0.974, 4.984, 0.283, 1.482, 2.391),
            auto_tuned: None,
        },
        "case2_loaded" => Variants {
            filter_only: filter(1.524e-7, 0.001, 1.0),
            long_t: g(1.524e-7, 0.001, 1.0, 10.17, 0.1, 1.0, 0.211),
            faster_valve: g(5.765e-7, 0.4183, 0.966, 28.91, 0.1, 0.274, 0.097),
            auto_tuned: None,
        },
        _ => return None,
    })
}

/// Thesis case 1; its controller is the default one (`ArcParams::default`).
pub fn case1() -> Scenario {
    Scenario::default()
}

pub fn case2() -> Scenario {
    let mut s = Scenario::default();
    s.road.speed = 13.0 / 3.6;
    Gains {
        filter_gain: 1.482e-7,
        filter_tau: 0.001,
        raising_gain: 1.0,
        kp: 5.023,
        kd: 23.1,
        period: 0.1,
        threshold: 1.483,
    }
    .apply(&mut s.arc);
    s
}

/// Case 1 with a full bucket (sheet: 0-4 500 kg).
pub fn case1_loaded() -> Scenario {
    let mut s = case1();
    s.payload.mass = 4500.0;
    Gains {
        filter_gain: 1.542e-7,
        filter_tau: 0.001,
        raising_gain: 1.0,
        kp: 300.0,
        kd: 0.1,
        period: 0.1,
        threshold: 0.104,
    }
    .apply(&mut s.arc);
    s
}

/// Case 2 with a full bucket.
pub fn case2_loaded() -> Scenario {
    let mut s = case2();
    s.payload.mass = 4500.0;
    Gains {
        filter_gain: 1.527e-7,
        filter_tau: 0.001,
        raising_gain: 1.0,
        kp: 16.14,
        kd: 0.1,
        period: 0.1,
        threshold: 0.381,
    }
    .apply(&mut s.arc);
    s
}

/// The 0.10 m bump of the first parameter sheet at 7 km/h: the machine is launched.
pub fn severe_bump() -> Scenario {
    let mut s = Scenario::default();
    s.road.front = Profile::Bump { height: 0.10, length: 0.9, position: 2.0 };
    Gains {
        filter_gain: 1.474e-7,
        filter_tau: 0.001,
        raising_gain: 1.0,
        kp: 51.68,
        kd: 2.768,
        period: 0.1,
        threshold: 1.391,
    }
    .apply(&mut s.arc);
    s
}

pub fn driveway() -> Scenario {
    let mut s = Scenario::default();
    s.road.speed = 10.0 / 3.6;
    s.road.front =
        Profile::Iso8608 { class: RoadClass::C, seed: 7, n_min: 0.05, n_max: 10.0, count: 200, fade_in: 2.0 };
    s.sim.duration = 20.0;
    Gains {
        filter_gain: 1.508e-7,
        filter_tau: 0.001,
        raising_gain: 1.0,
        kp: 17.32,
        kd: 0.261,
        period: 0.1,
        threshold: 1.475,
    }
    .apply(&mut s.arc);
    s
}

pub fn flat() -> Scenario {
    let mut s = Scenario::default();
    s.road.front = Profile::Flat;
    s
}
