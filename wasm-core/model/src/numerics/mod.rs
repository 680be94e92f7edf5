//! Numerics shared by the physics and the run loop: the integrator ([`integrate`]), the
//! ensemble lanes ([`lanes`]) and the transcendental functions with the same bits on every
//! platform ([`math`]).

pub mod integrate;
pub mod lanes;
pub mod math;
