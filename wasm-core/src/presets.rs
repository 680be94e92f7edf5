//! Built-in scenarios.

use crate::scenario::{Profile, RoadClass, Scenario};

/// A named built-in scenario.
pub struct Preset {
    pub name: &'static str,
    pub description: &'static str,
    pub build: fn() -> Scenario,
}

/// Every preset, in display order.
pub const PRESETS: [Preset; 4] = [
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
    Preset { name: "flat", description: "Flat road: the machine stands in static equilibrium", build: flat },
];

/// Look a preset up by name.
pub fn preset(name: &str) -> Option<Scenario> {
    PRESETS.iter().find(|p| p.name == name).map(|p| (p.build)())
}

pub fn case1() -> Scenario {
    Scenario::default()
}

pub fn case2() -> Scenario {
    let mut s = Scenario::default();
    s.road.speed = 13.0 / 3.6;
    s
}

pub fn driveway() -> Scenario {
    let mut s = Scenario::default();
    s.road.speed = 10.0 / 3.6;
    s.road.front =
        Profile::Iso8608 { class: RoadClass::C, seed: 7, n_min: 0.05, n_max: 10.0, count: 200, fade_in: 2.0 };
    s.sim.duration = 20.0;
    s
}

pub fn flat() -> Scenario {
    let mut s = Scenario::default();
    s.road.front = Profile::Flat;
    s
}
