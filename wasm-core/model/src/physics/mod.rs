//! The machine's physics: the chassis and boom ([`vehicle`]), the lift hydraulics, valve and
//! supply ([`hydraulics`]), the road under the tires ([`road`]), and the [`plant`] that
//! assembles them into one state-space right-hand side for a mode's circuit.

pub mod hydraulics;
pub mod plant;
pub mod road;
pub mod vehicle;
