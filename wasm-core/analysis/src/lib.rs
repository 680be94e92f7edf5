//! Analysis over RideLab's model ([`ridelab_model`]): ARC [`design`] (root locus, gain
//! margin, the critical gain), [`diagnose`] (warnings on a run: limit cycle, boom drift, low
//! margin), [`calibrate`] (fitting parameters to measured runs), [`robust`] (Monte Carlo over
//! the machine's spread), [`sweep`] (batch variants over parameter axes) and [`study`] (the
//! results the docs and the presentation print). Each calls the model's one runner.

pub mod calibrate;
pub mod design;
pub mod diagnose;
pub mod robust;
pub mod study;
pub mod sweep;
