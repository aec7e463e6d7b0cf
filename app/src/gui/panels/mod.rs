//! The window's own panels, shown with every view: the menu bar and the Help window (both made from the
//! action table), the source panel, the table of beacons heard, and the status bar.

pub mod beacons;
pub mod devices;
pub mod help;
pub mod menu;
pub mod source;
pub mod status_bar;
