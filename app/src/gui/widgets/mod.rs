//! The drawing several views share, with no state of the app: the waveform, the floor plot, the heatmap
//! as an image.

pub mod floor_plot;
pub mod heatmap;
pub mod waveform;
