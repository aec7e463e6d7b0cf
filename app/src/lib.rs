//! lumisurvey, the application: the command-line subcommands (and, to come, the eframe window and the cpal
//! capture), all built on `lumisurvey-core`.

pub mod cli;
