//! RideLab in the browser: a live [`session`] over the model (the current scenario, each
//! mode's last run reused while its inputs hold), the [`charts`] drawn from it with plotters,
//! and on wasm32 the [`wasm`] module, a thin wasm-bindgen layer that adds no behaviour.
//! The model and the analysis know nothing of this crate.

pub mod charts;
pub mod session;
pub mod ticks;

#[cfg(target_arch = "wasm32")]
pub mod wasm;
