//! Panels.

pub mod beacons;
pub mod source;
pub mod status_bar;
