//! lumisurvey, the application: the eframe window, the command-line subcommands, and the live capture they
//! share, all built on `lumisurvey-core`.

pub mod cameras;
pub mod capture;
pub mod cli;
mod files;
pub mod gui;
mod words;
