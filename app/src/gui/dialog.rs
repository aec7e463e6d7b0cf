//! The window's one file dialog (`egui_file`). Whoever asks for it (the session, a view) says what the chosen
//! path becomes: a command, applied like any other. Closing it without a choice, or opening another over it,
//! cancels it.
//!
//! The window opens it ([`FileDialog::open_in`]) in the folder asked for (a file's folder), else the open
//! survey's folder, else the folder last chosen in, else home, with a strip of places beside it (home,
//! documents, the export folder, the survey's folder, recent folders). Its folder and file icons are emoji that egui draws from its embedded
//! emoji fonts (egui's `monochrome_emoji_fonts` feature, which the workspace turns on).

use std::path::{Path, PathBuf};

use crate::gui::command::Command;
use crate::gui::places;
use crate::gui::settings::Settings;

/// The dialog window's ID, for the places strip to find it.
const DIALOG_ID: &str = "lumisurvey-file-dialog";
/// Where the dialog first appears: leaving room on its left for the places.
const DIALOG_POS: [f32; 2] = [200.0, 60.0];

/// A file dialog, open.
pub struct FileDialog {
    dialog: egui_file::FileDialog,
    chosen: Box<dyn Fn(PathBuf) -> Command>,
    cancelled: Option<Command>,
    /// The folder (or a file in it) the asker wants it to open in.
    start: Option<PathBuf>,
    /// Folders one click away, with their names.
    places: Vec<(String, PathBuf)>,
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
    /// A path was chosen: this is what it becomes, and the folder it was chosen in.
    Chosen(Command, PathBuf),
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
        let dialog = dialog.title(title).id(egui::Id::unique(DIALOG_ID)).default_pos(DIALOG_POS);
        Self { dialog, chosen: Box::new(chosen), cancelled: None, start, places: Vec::new() }
    }

    /// Shows it: in the folder asked for, else the open survey's, else the one last chosen in, else home;
    /// with the places of [`places::shortcuts`].
    pub fn open_in(&mut self, settings: &Settings) {
        let asked = self.start.as_deref().and_then(places::existing_folder);
        let survey = || settings.survey_path.as_deref().and_then(Path::parent).and_then(places::existing_folder);
        let recent = || settings.recent_folders.iter().find_map(|d| places::existing_folder(d));
        let folder = asked.or_else(survey).or_else(recent).or_else(places::home_dir);
        if let Some(folder) = folder {
            self.dialog.set_path(folder);
        }
        self.places = places::shortcuts(settings);
        self.dialog.open();
    }

    /// The folder it shows.
    pub fn directory(&self) -> &Path {
        self.dialog.directory()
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
        if self.dialog.visible() {
            self.places_ui(ctx);
        }
        if self.dialog.selected() {
            if let Some(path) = self.dialog.path() {
                let folder = if path.is_dir() { path } else { path.parent().unwrap_or(path) };
                return Answer::Chosen((self.chosen)(path.to_path_buf()), places::absolute(folder));
            }
            return Answer::Cancelled(self.cancelled.take());
        }
        if self.dialog.visible() { Answer::Open } else { Answer::Cancelled(self.cancelled.take()) }
    }

    /// The places, a column of buttons on the dialog's left; a click shows that folder.
    fn places_ui(&mut self, ctx: &egui::Context) {
        let id = egui::Id::unique(DIALOG_ID);
        let Some(rect) = ctx.memory(|m| m.area_rect(id)) else { return };
        let mut go = None;
        egui::Area::new(id.with("places"))
            .order(egui::Order::Foreground)
            .fixed_pos(rect.left_top())
            .pivot(egui::Align2::RIGHT_TOP)
            .show(ctx, |ui| {
                egui::Frame::window(ui.style()).show(ui, |ui| {
                    ui.set_max_width(170.0);
                    ui.strong("Places");
                    for (name, dir) in &self.places {
                        let current = dir == self.dialog.directory();
                        let button = ui.selectable_label(current, name).on_hover_text(dir.display().to_string());
                        if button.clicked() {
                            go = Some(dir.clone());
                        }
                    }
                });
            });
        if let Some(dir) = go {
            self.dialog.set_path(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;

    use super::*;
    use crate::gui::command::AppCommand;

    /// Every glyph `egui_file` draws (the titles' folder and disk, the up and refresh buttons, the folder and
    /// file icons of the list) is in the window's fonts, not a box.
    #[test]
    fn the_dialogs_icons_are_in_the_fonts() {
        use egui::epaint::text::{Fonts, TextOptions};
        let mut fonts = Fonts::new(TextOptions::default(), egui::FontDefinitions::default());
        let mut view = fonts.with_pixels_per_point(1.0);
        for c in "📁📂💾⬆⟲🗀🗋".chars() {
            assert!(view.has_glyph(&egui::FontId::proportional(14.0), c), "U+{:04X} ({c}) draws as a box", c as u32);
        }
    }

    #[test]
    fn a_dialog_opens_in_the_folder_asked_for_and_a_place_is_a_click_away() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-dialog-{}", std::process::id()));
        let (asked, recent) = (dir.join("survey"), dir.join("recent"));
        std::fs::create_dir_all(&asked).unwrap();
        std::fs::create_dir_all(&recent).unwrap();
        let mut settings = Settings::default();
        settings.remember_folder(&recent);
        let mut dialog = FileDialog::open_file("t", Some(asked.join("s.ron")), "ron", |_| AppCommand::ShowHelp.into());
        dialog.open_in(&settings);
        assert_eq!(dialog.directory(), asked);
        // Nothing asked: the folder chosen in last.
        let mut unasked = FileDialog::open_file("t", None, "ron", |_| AppCommand::ShowHelp.into());
        unasked.open_in(&settings);
        assert_eq!(unasked.directory(), recent);

        // egui_file's own path and name fields carry no accessible label: not this test's to check.
        let builder = Harness::builder().with_size(egui::vec2(1000.0, 800.0)).with_accessibility_check(false);
        let mut h = builder.build_ui_state(
            |ui, d: &mut FileDialog| {
                let _ = d.ui(ui.ctx());
            },
            dialog,
        );
        h.run_steps(3);
        if places::home_dir().is_some_and(|home| home.is_dir()) {
            h.get_by_label("Home");
        }
        h.get_by_label("recent").click();
        h.run_steps(2);
        assert_eq!(h.state().directory(), recent);
    }
}
