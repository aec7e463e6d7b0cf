//! The views.

pub mod live;
pub mod survey;
