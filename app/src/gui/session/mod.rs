//! The capture.

pub mod data;
