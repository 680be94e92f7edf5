//! The modes: which ride control runs (no control, ARC, PRC), the one table every layer reads.

use serde::{Deserialize, Serialize};

/// Which ride control runs.
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// No ride control: valve closed.
    None,
    /// Active ride control (thesis ch. 4-5).
    Arc,
    /// Passive ride control: accumulator + orifice.
    Prc,
}

/// One row of [`MODES`], the table every layer reads: the CLI and the API parse names with
/// it, the charts take labels and colours from it, and the browser gets it through WASM
/// (labels, CSS colours).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ModeInfo {
    pub mode: Mode,
    /// The name in the API, the CLI and the report (`none`, `arc`, `prc`).
    pub name: &'static str,
    /// The name shown to people.
    pub label: &'static str,
    /// Chart and UI colour, sRGB.
    pub rgb: (u8, u8, u8),
    /// The same colour for CSS.
    pub css: &'static str,
    /// Line width on the time charts, × the charts' line width: the modes differ in width as
    /// well as in hue and lightness, so that they stay apart on a projector, in grey and for
    /// colour-blind viewers.
    pub line_width: f64,
    /// A run's cost against no control's on the same scenario (measured in the browser's
    /// WASM build, where PRC's gas law costs about twice no control's step): how the page
    /// shares modes between its worker and itself, and the order a native report starts them
    /// in (the costliest first).
    pub cost: f64,
    pub description: &'static str,
}

/// Every mode, in the order the UI and the reports list them.
pub const MODES: [ModeInfo; 3] = [
    ModeInfo {
        mode: Mode::None,
        name: "none",
        label: "no control",
        // Charcoal: 2.8:1 in luminance against ARC's blue, so that the two stay apart on a
        // projector (a mid grey is as light as the blue); 15:1 on white.
        rgb: (31, 41, 55),
        css: "#1f2937",
        line_width: 2.0,
        cost: 1.0,
        description: "no ride control: the lift cylinders' valve stays closed",
    },
    ModeInfo {
        mode: Mode::Arc,
        name: "arc",
        label: "ARC",
        rgb: (37, 99, 235),
        css: "#2563eb",
        line_width: 1.0,
        cost: 1.0,
        description: "active ride control: the load pressure's high-pass filter and the boom's PD drive the valve",
    },
    ModeInfo {
        mode: Mode::Prc,
        name: "prc",
        label: "PRC",
        // A dark orange: 5.2:1 on white, readable as text (WCAG asks 4.5:1).
        rgb: (194, 65, 12),
        css: "#c2410c",
        line_width: 1.0,
        cost: 2.0,
        description: "passive ride control: an accumulator behind an orifice on the piston side",
    },
];

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::None, Mode::Arc, Mode::Prc];
    /// The modes a run, batch or study runs when none are named, on every surface (CLI, API,
    /// Python, Ray): all three, the comparison that is the point of a run.
    pub const DEFAULT: [Mode; 3] = Mode::ALL;
    pub fn info(self) -> &'static ModeInfo {
        // MODES lists the modes in declaration order (tested).
        &MODES[self as usize]
    }
    pub fn name(self) -> &'static str {
        self.info().name
    }
    pub fn label(self) -> &'static str {
        self.info().label
    }
    pub fn rgb(self) -> (u8, u8, u8) {
        self.info().rgb
    }
    pub fn parse(s: &str) -> Option<Mode> {
        let s = s.trim();
        MODES.iter().find(|m| m.name == s).map(|m| m.mode)
    }
    /// A comma-separated list (`none,arc,prc`): each name known; a repeated mode counts once,
    /// in the order first named; empty parts are skipped (an empty list is the caller's call).
    pub fn parse_list(list: &str) -> Result<Vec<Mode>, String> {
        let mut out = Vec::new();
        for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let m = Mode::parse(part).ok_or_else(|| {
                format!("unknown mode `{part}`; known: {}", MODES.iter().map(|m| m.name).collect::<Vec<_>>().join(", "))
            })?;
            out.push(m);
        }
        Ok(Mode::unique(out))
    }
    /// Each mode once, in the order first given.
    pub fn unique(modes: Vec<Mode>) -> Vec<Mode> {
        let mut out: Vec<Mode> = Vec::with_capacity(modes.len());
        for m in modes {
            if !out.contains(&m) {
                out.push(m);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_modes_table_is_complete_and_consistent() {
        assert_eq!(MODES.map(|m| m.mode), Mode::ALL);
        for m in MODES {
            assert_eq!(Mode::parse(m.name), Some(m.mode));
            assert_eq!(serde_json::to_value(m.mode).unwrap(), m.name, "the serde name is the table's");
            let (r, g, b) = m.rgb;
            assert_eq!(m.css, format!("#{r:02x}{g:02x}{b:02x}"), "{}", m.name);
        }
        // Colours that stay apart: WCAG relative luminance and contrast ratios.
        let lum = |(r, g, b): (u8, u8, u8)| {
            let c = |v: u8| {
                let v = v as f64 / 255.0;
                if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            };
            0.2126 * c(r) + 0.7152 * c(g) + 0.0722 * c(b)
        };
        let contrast = |a: f64, b: f64| (a.max(b) + 0.05) / (a.min(b) + 0.05);
        for m in MODES {
            assert!(contrast(lum(m.rgb), 1.0) >= 4.5, "{} text on white: {:.2}", m.name, contrast(lum(m.rgb), 1.0));
        }
        let [none, arc, prc] = MODES.map(|m| lum(m.rgb));
        assert!(contrast(none, arc) >= 2.5, "no control against ARC: {:.2}", contrast(none, arc));
        assert!(contrast(none, prc) >= 2.5, "no control against PRC: {:.2}", contrast(none, prc));
        // ARC and PRC are as light as each other: hue (blue against orange, apart for the
        // common colour blindnesses) and the no-control line's width tell them from the rest.
        assert!(MODES[0].line_width > MODES[1].line_width && MODES[0].line_width > MODES[2].line_width);
        assert_eq!(Mode::parse_list(" arc, none,arc ,,prc").unwrap(), vec![Mode::Arc, Mode::None, Mode::Prc]);
        assert!(Mode::parse_list("arc,bogus").unwrap_err().contains("known: none, arc, prc"));
        assert!(Mode::parse_list("").unwrap().is_empty());
    }
}
