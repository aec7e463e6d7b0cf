//! The window's one file dialog (`egui_file`). Whoever asks for it (the session, a view) says what the chosen
//! path becomes: a command, applied like any other. Closing it without a choice, or opening another over it,
//! cancels it.

use std::path::{Path, PathBuf};

use crate::gui::command::Command;

/// A file dialog, open.
pub struct FileDialog {
    dialog: egui_file::FileDialog,
    chosen: Box<dyn Fn(PathBuf) -> Command>,
    cancelled: Option<Command>,
}

impl std::fmt::Debug for FileDialog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileDialog").field("cancelled", &self.cancelled).finish_non_exhaustive()
    }
}

/// How a dialog stands after a frame.
#[derive(Debug, PartialEq)]
pub enum Answer {
    Open,
    /// A path was chosen: this is what it becomes.
    Chosen(Command),
    /// Closed without a choice: what the asker wanted to hear then, if anything.
    Cancelled(Option<Command>),
}

/// Shows folders and the files whose extension is one of `extensions` (comma-separated, any case).
fn filter(extensions: &'static str) -> egui_file::Filter<PathBuf> {
    Box::new(move |p: &Path| {
        p.is_dir() || p.extension().is_some_and(|e| extensions.split(',').any(|x| e.eq_ignore_ascii_case(x)))
    })
}

impl FileDialog {
    fn new(
        dialog: egui_file::FileDialog,
        title: &str,
        start: Option<PathBuf>,
        chosen: impl Fn(PathBuf) -> Command + 'static,
    ) -> Self {
        let mut dialog = dialog.title(title);
        if let Some(start) = start {
            dialog = dialog.initial_path(start);
        }
        dialog.open();
        Self { dialog, chosen: Box::new(chosen), cancelled: None }
    }

    /// A file to open, of one of `extensions`.
    pub fn open_file(
        title: &str,
        start: Option<PathBuf>,
        extensions: &'static str,
        chosen: impl Fn(PathBuf) -> Command + 'static,
    ) -> Self {
        let dialog = egui_file::FileDialog::open_file().show_files_filter(filter(extensions)).show_rename(false);
        Self::new(dialog, title, start, chosen)
    }

    /// A file to save to, `default_name` offered.
    pub fn save_file(
        title: &str,
        start: Option<PathBuf>,
        extensions: &'static str,
        default_name: &str,
        chosen: impl Fn(PathBuf) -> Command + 'static,
    ) -> Self {
        let dialog = egui_file::FileDialog::save_file()
            .default_filename(default_name)
            .show_files_filter(filter(extensions))
            .show_rename(false);
        Self::new(dialog, title, start, chosen)
    }

    pub fn folder(title: &str, start: Option<PathBuf>, chosen: impl Fn(PathBuf) -> Command + 'static) -> Self {
        Self::new(egui_file::FileDialog::select_folder(), title, start, chosen)
    }

    /// Offers no button to make a folder (where nothing is written).
    #[must_use]
    pub fn without_new_folder(mut self) -> Self {
        self.dialog = self.dialog.show_new_folder(false);
        self
    }

    /// `command` is applied if the dialog closes without a choice.
    #[must_use]
    pub fn on_cancel(mut self, command: impl Into<Command>) -> Self {
        self.cancelled = Some(command.into());
        self
    }

    /// Cancels it: what the asker wanted to hear then.
    pub fn cancel(self) -> Option<Command> {
        self.cancelled
    }

    pub fn ui(&mut self, ctx: &egui::Context) -> Answer {
        self.dialog.show(ctx);
        if self.dialog.selected() {
            if let Some(path) = self.dialog.path() {
                return Answer::Chosen((self.chosen)(path.to_path_buf()));
            }
            return Answer::Cancelled(self.cancelled.take());
        }
        if self.dialog.visible() { Answer::Open } else { Answer::Cancelled(self.cancelled.take()) }
    }
}
