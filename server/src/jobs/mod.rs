//! The job runtime: every kind of work the server computes off the request path, and what
//! bounds it. The [`registry`] of active jobs (cancel flags, progress channels), the work
//! [`budget`] every job books before it is accepted, [`batch`]es of variants on the worker
//! pool, [`search`]es (calibrations and tunings) and the [`compute`] queue single runs and
//! robustness studies go through, the event streams' own budget ([`streams`]) and the open
//! stepping [`sessions`]. Routes call these; nothing here knows a route.

pub mod batch;
pub mod budget;
pub mod compute;
pub mod registry;
pub mod search;
pub mod sessions;
pub mod streams;
