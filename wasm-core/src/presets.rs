//! Built-in scenarios.

use crate::scenario::{Arc, Profile, RoadClass, Scenario};

/// A named built-in scenario.
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub build: fn() -> Scenario,
}

/// Every preset, in display order.
pub const PRESETS: [Preset; 6] = [
    Preset {
        name: "case1",
        description: "Thesis case 1: 0.10 m x 0.9 m speed bump at 1st-gear max speed (7 km/h), empty bucket",
        build: case1,
    },
    Preset {
        name: "case2",
        description: "Thesis case 2: the same bump at 2nd-gear max speed (13 km/h), empty bucket",
        build: case2,
    },
    Preset {
        name: "driveway",
        description: "Random ISO 8608 class C driveway at 10 km/h for 20 s, empty bucket",
        build: driveway,
    },
    Preset {
        name: "case1_loaded",
        description: "Case 1 carrying 4.5 t in the bucket: the load-and-carry duty ride control exists for",
        build: case1_loaded,
    },
    Preset { name: "case2_loaded", description: "Case 2 carrying 4.5 t in the bucket", build: case2_loaded },
    Preset { name: "flat", description: "Flat road: the machine stands in static equilibrium", build: flat },
];

/// Look a preset up by name.
pub fn preset(name: &str) -> Option<Scenario> {
    PRESETS.iter().find(|p| p.name == name).map(|p| (p.build)())
}

/// The seven controller gains the presets tune (the search space of examples/tune.rs); the
/// rest of the controller keeps its defaults.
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
    pub fn apply(&self, arc: &mut Arc) {
        arc.filter_gain = self.filter_gain;
        arc.filter_tau = self.filter_tau;
        arc.raising_gain = self.raising_gain;
        arc.kp = self.kp;
        arc.kd = self.kd;
        arc.period = self.period;
        arc.threshold = self.threshold;
    }
}

pub fn case1() -> Scenario {
    Scenario::default()
}

pub fn case2() -> Scenario {
    let mut s = Scenario::default();
    s.road.speed = 13.0 / 3.6;
    // Controller tuned for this case (examples/tune.rs, same search and ranking as case 1).
    Gains {
        filter_gain: 5.5e-8,
        filter_tau: 0.0025,
        raising_gain: 0.2,
        kp: 45.0,
        kd: 0.15,
        period: 0.75,
        threshold: 2.6,
    }
    .apply(&mut s.arc);
    s
}

/// Case 1 with a full bucket (sheet: 0-4 500 kg).
pub fn case1_loaded() -> Scenario {
    let mut s = case1();
    s.payload.mass = 4500.0;
    Gains { filter_gain: 9.3e-8, filter_tau: 0.17, raising_gain: 1.0, kp: 32.0, kd: 4.7, period: 1.4, threshold: 4.25 }
        .apply(&mut s.arc);
    s
}

/// Case 2 with a full bucket.
pub fn case2_loaded() -> Scenario {
    let mut s = case2();
    s.payload.mass = 4500.0;
    Gains {
        filter_gain: 2.8e-8,
        filter_tau: 0.0136,
        raising_gain: 0.18,
        kp: 91.0,
        kd: 9.0,
        period: 0.065,
        threshold: 3.6,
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
        filter_gain: 1.0e-7,
        filter_tau: 0.002,
        raising_gain: 0.75,
        kp: 80.0,
        kd: 1.3,
        period: 0.18,
        threshold: 4.4,
    }
    .apply(&mut s.arc);
    s
}

pub fn flat() -> Scenario {
    let mut s = Scenario::default();
    s.road.front = Profile::Flat;
    s
}
