//! The `lumisurvey` binary: parses the command line and hands off to the library.

fn main() -> std::process::ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    lumisurvey::cli::run(std::env::args_os())
}
