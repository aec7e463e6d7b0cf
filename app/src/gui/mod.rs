//! The window: one eframe `App` that routes. The [`session`] owns the capture; the [`views`] (Live, with the
//! debugger when frozen; Survey) each own their state and draw the middle of the window; [`panels`] are the
//! window's own (menus, source, beacons heard, status); [`widgets`] the drawing several views share. Views
//! and panels draw and ask for [`Command`]s through a [`context::Context`]; the window applies them after
//! drawing, by one exhaustive match. The menus, the keys and the Help window are made from one table of
//! [`actions`]; slow work runs as [`jobs`]. Saved settings ([`Settings`]) live apart from all of it.

mod actions;
mod command;
mod context;
mod dialog;
mod dropped;
mod jobs;
mod panels;
mod places;
mod session;
mod settings;
mod theme;
mod views;
mod widgets;

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use lumisurvey_core::survey::Survey;

use actions::{ActionStates, WindowAction, commands_from_keys};
pub use command::{AppCommand, Command};
pub use context::Notice;
use context::{Context, Outbox};
use dialog::{Answer, FileDialog};
use jobs::Spawner;
use panels::source::SourcePanel;
pub use session::{Session, SessionCommand, Status};
pub use settings::{Settings, SimSettings, SourceKind};
pub use theme::Theme;
pub use views::ViewId;
pub use views::live::LiveCommand;
use views::live::LiveView;
pub use views::localize::LocalizeCommand;
use views::localize::LocalizeView;
use views::survey::SurveyView;
pub use views::survey::{SurveyCommand, document};
use views::{View, Views};

/// The key eframe saves the settings under.
const SETTINGS_KEY: &str = "lumisurvey-settings";

/// The application.
pub struct LumiApp {
    settings: Settings,
    session: Session,
    views: Views,
    source_panel: SourcePanel,
    /// The message in the status bar: what was saved where, or what went wrong.
    notice: Option<Notice>,
    dialog: Option<FileDialog>,
    show_help: bool,
    /// The theme the context was last given.
    applied_theme: Option<Theme>,
    /// The window's width last frame, points (the source panel hides itself in a narrow one).
    width_px: f32,
    /// The window's context once known (eframe's, or a test's harness): jobs wake it, Quit closes it.
    ctx: Option<egui::Context>,
}

impl std::fmt::Debug for LumiApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LumiApp")
            .field("settings", &self.settings)
            .field("status", self.session.status())
            .finish_non_exhaustive()
    }
}

/// Making the window.
impl LumiApp {
    /// The app with these settings; nothing runs until [`Self::apply`]`(SessionCommand::Start)`.
    pub fn new(settings: Settings) -> Self {
        Self::with_data_dir(settings, document::default_data_dir())
    }

    /// The app keeping its journal of unsaved surveys in `data_dir`. Opens the last survey (the first time,
    /// the embedded demo) and offers to recover a journal left behind.
    pub fn with_data_dir(settings: Settings, data_dir: PathBuf) -> Self {
        let mut out = Outbox::default();
        let survey = SurveyView::open(&settings, data_dir, &mut out);
        let (_, notice, _) = out.take();
        Self {
            source_panel: SourcePanel::new(&settings),
            settings,
            session: Session::default(),
            views: Views {
                live: LiveView::default(),
                survey,
                localize: LocalizeView::default(),
                light: views::light::LightView::default(),
                photos: views::photos::PhotoView::default(),
            },
            notice,
            dialog: None,
            show_help: false,
            width_px: settings::WIDE_WINDOW_PX,
            applied_theme: None,
            ctx: None,
        }
    }

    /// The app as eframe creates it: the saved settings (less what the command line overrides), the
    /// theme, and the capture started.
    pub fn from_storage(cc: &eframe::CreationContext<'_>, overrides: Overrides) -> Self {
        let mut settings: Settings =
            cc.storage.and_then(|s| eframe::get_value::<Settings>(s, SETTINGS_KEY)).unwrap_or_default().sanitized();
        if let Some(source) = overrides.source {
            settings.source = source;
        }
        if let Some(wav) = overrides.wav {
            settings.source = SourceKind::Wav;
            settings.wav_path = Some(wav);
        }
        if let Some(window_s) = overrides.window_s.filter(|w| w.is_finite()) {
            settings.window_s = window_s.clamp(settings::WINDOW_RANGE_S.0, settings::WINDOW_RANGE_S.1);
        }
        if let Some(theme) = overrides.theme {
            settings.theme = theme;
        }
        settings.theme.apply(&cc.egui_ctx);
        let mut app = Self::new(settings);
        app.set_repaint_context(cc.egui_ctx.clone());
        app.apply(SessionCommand::Start);
        match overrides.photos.len() {
            0 => {}
            1 => app.apply(views::photos::PhotoCommand::Open(overrides.photos[0].clone())),
            _ => app.apply(views::photos::PhotoCommand::OpenMany(overrides.photos)),
        }
        if app.views.photos.has_photo() {
            app.apply(AppCommand::ShowView(ViewId::Photos));
        }
        app
    }

    /// Wakes this context when the capture or a job has news (the window, or a test's harness).
    pub fn set_repaint_context(&mut self, ctx: egui::Context) {
        self.session.set_repaint_context(ctx.clone());
        self.ctx = Some(ctx);
    }

    /// Opens `survey` as a new survey with no file (the benchmark's large one).
    pub fn open_unsaved_survey(&mut self, survey: Survey) {
        self.views.survey.open_unsaved(survey, &mut self.settings);
    }
}

/// Reading the window's state.
impl LumiApp {
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.settings
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn notice(&self) -> Option<&Notice> {
        self.notice.as_ref()
    }

    pub fn live(&self) -> &LiveView {
        &self.views.live
    }

    pub fn survey(&self) -> &SurveyView {
        &self.views.survey
    }

    pub fn survey_mut(&mut self) -> &mut SurveyView {
        &mut self.views.survey
    }

    pub fn localize(&self) -> &LocalizeView {
        &self.views.localize
    }
}

/// Applying commands.
impl LumiApp {
    /// Applies a command, and those it asks for in turn.
    pub fn apply(&mut self, command: impl Into<Command>) {
        let mut queue = VecDeque::from([command.into()]);
        while let Some(command) = queue.pop_front() {
            let mut out = Outbox::default();
            self.route(command, &mut out);
            queue.extend(self.take(out));
        }
    }

    /// The one match: each command to whoever does it.
    fn route(&mut self, command: Command, out: &mut Outbox) {
        let jobs = self.spawner();
        let settings = &mut self.settings;
        match command {
            Command::App(c) => self.apply_app(c),
            Command::Session(c) => {
                if let SessionCommand::LoadWav(path) = &c {
                    self.source_panel.set_wav_path(path);
                }
                self.session.apply(c, settings, out);
            }
            Command::Live(c) => {
                self.views.live.apply(c, &mut Context { session: &self.session, settings, jobs: &jobs, out });
            }
            Command::Survey(c) => {
                self.views.survey.apply(c, &mut Context { session: &self.session, settings, jobs: &jobs, out });
            }
            Command::Localize(c) => {
                self.views.localize.apply(c, &mut Context { session: &self.session, settings, jobs: &jobs, out });
            }
            Command::Light(c) => {
                self.views.light.apply(c, &mut Context { session: &self.session, settings, jobs: &jobs, out });
            }
            Command::Photos(c) => {
                self.views.photos.apply(c, &mut Context { session: &self.session, settings, jobs: &jobs, out });
            }
        }
    }

    fn apply_app(&mut self, command: AppCommand) {
        match command {
            AppCommand::ShowView(view) => self.settings.view = view,
            AppCommand::ShowHelp => self.show_help = true,
            AppCommand::ToggleSourcePanel => self.settings.source_panel = Some(!self.shows_source_panel()),
            AppCommand::Close => {
                if let Some(ctx) = &self.ctx {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
        }
    }

    /// Takes the outbox: the notice shown, the dialog opened (cancelling one open before); returns the
    /// commands asked for.
    fn take(&mut self, mut out: Outbox) -> Vec<Command> {
        let (mut commands, notice, dialogs) = out.take();
        if notice.is_some() {
            self.notice = notice;
        }
        for mut dialog in dialogs {
            dialog.open_in(&self.settings);
            if let Some(old) = self.dialog.replace(dialog) {
                commands.extend(old.cancel());
            }
        }
        commands
    }

    fn spawner(&self) -> Spawner {
        let waker = self.ctx.clone().map(|ctx| Arc::new(move || ctx.request_repaint()) as crate::capture::Waker);
        Spawner::threads(waker)
    }

    /// How every action stands now, as its owner says.
    fn action_states(&self) -> ActionStates {
        let mut states = ActionStates::default();
        for view in ViewId::ALL {
            states.set_checked(WindowAction::ShowView(view), self.settings.view == view);
        }
        states.set_checked(WindowAction::ToggleSourcePanel, self.shows_source_panel());
        self.session.action_states(&self.settings, &mut states);
        for view in self.views.iter() {
            view.action_states(&mut states);
        }
        states
    }
}

/// Each frame.
impl LumiApp {
    /// Takes what the capture sent, then lets every view take its part (a tag its detections, a job's
    /// result). Never waits.
    pub fn logic(&mut self, ctx: &egui::Context) {
        let started = Instant::now();
        let mut out = Outbox::default();
        self.session.logic(&mut self.settings, &mut out);
        let doc = self.views.survey.doc();
        self.views.localize.offer_open_survey(doc.generation, &doc.survey, doc.path.as_deref());
        self.views.light.offer_open_survey(doc.generation, &doc.survey);
        let jobs = self.spawner();
        for view in self.views.iter_mut() {
            view.logic(&mut Context {
                session: &self.session,
                settings: &mut self.settings,
                jobs: &jobs,
                out: &mut out,
            });
        }
        for command in self.take(out) {
            self.apply(command);
        }
        if self.session.is_capturing() && !self.views.iter().any(View::holds_still) {
            ctx.request_repaint_after(Duration::from_millis(16));
        }
        self.session.add_frame_time(started.elapsed(), true);
    }

    /// Draws the whole window, then applies what was asked.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let started = Instant::now();
        if self.ctx.is_none() {
            self.ctx = Some(ui.ctx().clone());
        }
        let mut out = Outbox::default();
        let states = self.action_states();
        // A prompt is waiting for its answer: no key may change what it is about.
        if !self.views.iter().any(View::is_modal) {
            for command in commands_from_keys(ui.ctx(), self.settings.view, &states) {
                out.ask(command);
            }
        }
        dropped::ask(&ui.ctx().input(|i| i.raw.dropped_files.clone()), self.settings.view, &mut out);
        self.panels_ui(ui, &states, &mut out);
        let jobs = self.spawner();
        let shown = self.settings.view;
        let mut cx = Context { session: &self.session, settings: &mut self.settings, jobs: &jobs, out: &mut out };
        self.views.get_mut(shown).ui(ui, &mut cx);
        for view in self.views.iter_mut() {
            view.overlay_ui(ui.ctx(), &mut cx);
        }
        if self.show_help {
            panels::help::ui(ui.ctx(), &mut self.show_help);
        }
        self.dialog_ui(ui.ctx(), &mut out);
        for command in self.take(out) {
            self.apply(command);
        }
        // The menu's radio buttons change the setting while drawing: the theme follows it here, at once.
        if self.applied_theme != Some(self.settings.theme) {
            self.settings.theme.apply(ui.ctx());
            self.applied_theme = Some(self.settings.theme);
            ui.ctx().request_repaint();
        }
        self.session.add_frame_time(started.elapsed(), false);
    }

    /// The source panel shows as the user said, else in a wide window.
    fn shows_source_panel(&self) -> bool {
        self.settings.source_panel.unwrap_or(self.width_px >= settings::WIDE_WINDOW_PX)
    }

    /// The menu bar, the status bar, the source panel and the table of beacons heard.
    fn panels_ui(&mut self, ui: &mut egui::Ui, states: &ActionStates, out: &mut Outbox) {
        let wants_devices = matches!(self.settings.source, SourceKind::Auto | SourceKind::Device);
        if wants_devices && self.session.devices().is_none() {
            out.ask(SessionCommand::RefreshDevices);
        }
        egui::Panel::top("menu").show(ui, |ui| {
            egui::MenuBar::new().ui(ui, |ui| panels::menu::ui(ui, states, &mut self.settings, out));
        });
        egui::Panel::bottom("status").show(ui, |ui| {
            out.extend(panels::status_bar::ui(ui, &self.session, &self.settings, self.notice.as_ref()));
        });
        self.width_px = ui.ctx().content_rect().width();
        if self.shows_source_panel() {
            egui::Panel::left("source").resizable(true).default_size(290.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    out.extend(self.source_panel.ui(ui, &mut self.settings, &self.session));
                });
            });
        }
        let labels = self.views.survey.labels();
        egui::Panel::bottom("beacons").resizable(true).default_size(170.0).show(ui, |ui| {
            out.extend(panels::beacons::ui(ui, self.session.table(), &labels, self.session.now_s()));
        });
    }

    fn dialog_ui(&mut self, ctx: &egui::Context, out: &mut Outbox) {
        let Some(dialog) = &mut self.dialog else { return };
        match dialog.ui(ctx) {
            Answer::Open => return,
            Answer::Chosen(command, folder) => {
                self.settings.remember_folder(&folder);
                out.ask(command);
            }
            Answer::Cancelled(command) => out.extend(command),
        }
        self.dialog = None;
    }
}

impl eframe::App for LumiApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        LumiApp::logic(self, ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        // A recording in progress is completed, not lost.
        self.session.finish_recording(&mut Outbox::default());
    }
}

/// What the command line says over the saved settings.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub source: Option<SourceKind>,
    pub wav: Option<PathBuf>,
    pub window_s: Option<f64>,
    pub theme: Option<Theme>,
    /// Photos to open in the Photos view.
    pub photos: Vec<PathBuf>,
}

/// The window's icon, built into the binary: `assets/icon/lumisurvey.svg` drawn at 128 px (`make install`
/// gives the desktop the 256 px one). Not 256 px here: X11 sets a window's icon in one request, and 256 x 256
/// pixels of 4 bytes are more than an X server takes in one, so that icon was silently left empty.
const ICON_PNG: &[u8] = include_bytes!("../../../assets/icon/lumisurvey-128.png");

/// The window's icon; `None` (the desktop's default icon) if it cannot be decoded.
fn window_icon() -> Option<egui::IconData> {
    eframe::icon_data::from_png_bytes(ICON_PNG).map_err(|e| log::warn!("the window icon does not decode: {e}")).ok()
}

/// Opens the window on the saved settings (the first time: the microphone, else a simulated beacon).
pub fn run(overrides: Overrides) -> anyhow::Result<()> {
    let mut viewport = egui::ViewportBuilder::default()
        .with_title("lumisurvey")
        .with_app_id("lumisurvey")
        .with_inner_size([1280.0, 800.0])
        .with_min_inner_size([640.0, 420.0]);
    if let Some(icon) = window_icon() {
        viewport = viewport.with_icon(icon);
    }
    let options = eframe::NativeOptions { viewport, ..Default::default() };
    eframe::run_native("lumisurvey", options, Box::new(|cc| Ok(Box::new(LumiApp::from_storage(cc, overrides)))))
        .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

#[cfg(test)]
mod survey_tests;
#[cfg(test)]
mod tests;
