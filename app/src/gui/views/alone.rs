//! One view by itself, for the views' tests: what the window does for a view each frame (its logic, its
//! drawing, its prompts, and its own commands applied through its `apply`), without the window. What the
//! view asks of the window or of another view is kept, not applied, and so is what it tells the status bar.

use egui_kittest::{Harness, HarnessBuilder};

use super::View;
use super::light::{LightCommand, LightView};
use super::live::{LiveCommand, LiveView};
use super::localize::{LocalizeCommand, LocalizeView};
use super::photos::{PhotoCommand, PhotoView};
use super::survey::{SurveyCommand, SurveyView};
use crate::gui::command::Command;
use crate::gui::context::{Context, Notice, Outbox};
use crate::gui::jobs::Spawner;
use crate::gui::session::Session;
use crate::gui::settings::Settings;

/// A view with commands of its own, which the window's one match routes to it.
pub trait Routed: View {
    type Own;
    /// The view's own command in `command`, or `command` back.
    fn own(command: Command) -> Result<Self::Own, Command>;
    fn apply_own(&mut self, command: Self::Own, cx: &mut Context<'_>);

    /// What a frame runs before drawing: the view's logic, or less of it where the test feeds the view what
    /// the logic would take from the session.
    fn logic_alone(&mut self, cx: &mut Context<'_>) {
        self.logic(cx);
    }
}

/// A view, what it reads, and what it asked of the window and told the user, in order.
pub struct Alone<V> {
    pub view: V,
    pub session: Session,
    pub settings: Settings,
    pub asked: Vec<Command>,
    pub said: Vec<Notice>,
}

impl<V: Routed + 'static> Alone<V> {
    pub fn new(view: V, session: Session, settings: Settings) -> Self {
        Self { view, session, settings, asked: Vec::new(), said: Vec::new() }
    }

    /// The view alone in a harness of `size` points.
    pub fn harness(self, size: [f32; 2]) -> Harness<'static, Self> {
        self.harness_from(Harness::builder().with_size(egui::Vec2::from(size)))
    }

    /// The view alone in the harness `builder` builds.
    pub fn harness_from(self, builder: HarnessBuilder<Self>) -> Harness<'static, Self> {
        builder.build_ui_state(Self::frame, self)
    }

    /// One frame as the window runs it for the view shown.
    pub fn frame(ui: &mut egui::Ui, a: &mut Self) {
        let jobs = Spawner::inline();
        let mut out = Outbox::default();
        let mut cx = Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out };
        a.view.logic_alone(&mut cx);
        a.view.ui(ui, &mut cx);
        a.view.overlay_ui(ui.ctx(), &mut cx);
        a.keep(out);
    }

    /// Applies `command` as the window would.
    pub fn apply(&mut self, command: V::Own) {
        let jobs = Spawner::inline();
        let mut out = Outbox::default();
        self.view.apply_own(
            command,
            &mut Context { session: &self.session, settings: &mut self.settings, jobs: &jobs, out: &mut out },
        );
        self.keep(out);
    }

    /// The view's own commands in `out` applied (and what they ask kept), the rest kept.
    fn keep(&mut self, mut out: Outbox) {
        let (commands, notice, _) = out.take();
        self.said.extend(notice);
        for command in commands {
            match V::own(command) {
                Ok(own) => self.apply(own),
                Err(other) => self.asked.push(other),
            }
        }
    }

    /// What the user was told last.
    pub fn last_said(&self) -> &str {
        self.said.last().map_or("", |n| n.text.as_str())
    }
}

macro_rules! routed {
    ($view:ty, $own:ty, $variant:ident $(, $extra:item)*) => {
        impl Routed for $view {
            type Own = $own;
            fn own(command: Command) -> Result<$own, Command> {
                match command {
                    Command::$variant(c) => Ok(c),
                    other => Err(other),
                }
            }
            fn apply_own(&mut self, command: $own, cx: &mut Context<'_>) {
                self.apply(command, cx);
            }
            $($extra)*
        }
    };
}

routed!(LiveView, LiveCommand, Live);
routed!(SurveyView, SurveyCommand, Survey);
// The tests feed the view the detections of a walk on a clock of their own: the session's, empty, would
// start its tracking again.
routed!(
    LocalizeView,
    LocalizeCommand,
    Localize,
    fn logic_alone(&mut self, cx: &mut Context<'_>) {
        self.load_map(cx);
        self.load_light(cx);
    }
);
routed!(LightView, LightCommand, Light);
routed!(PhotoView, PhotoCommand, Photos);
