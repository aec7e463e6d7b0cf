//! Widgets.

pub mod waveform;
