//! lumisurvey, the application: the command-line subcommands and the live capture (and, to come, the eframe
//! window), all built on `lumisurvey-core`.

pub mod capture;
pub mod cli;
