//! One view by itself, for the views' tests: what the window does for a view each frame, without the window
//! (`LumiApp::logic` and `LumiApp::show`): the view's logic and its commands applied, then its drawing and
//! prompts and their commands applied; a command that asks for more of the view's own is followed in turn,
//! as the window's queue does. What the view asks of the window or of another view is kept, not applied, and
//! so is what it tells the status bar; a file dialog it opens is dropped.

use std::collections::VecDeque;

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
    /// The view's command enum (the payload of its variant of `Command`).
    type Own;
    /// The view's own command in `command`, or `command` back.
    fn own(command: Command) -> Result<Self::Own, Command>;
    /// The view's `apply`.
    fn apply_own(&mut self, command: Self::Own, cx: &mut Context<'_>);

    /// What a frame runs before drawing: the view's logic, or, where a test feeds the view what the logic
    /// would take from the session, the rest of it.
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

    /// One frame as the window runs it for the view shown: its logic, and what that asks, before drawing.
    pub fn frame(ui: &mut egui::Ui, a: &mut Self) {
        let jobs = Spawner::inline();
        let mut out = Outbox::default();
        a.view.logic_alone(&mut Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out });
        a.route(out);
        let mut out = Outbox::default();
        let mut cx = Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out };
        a.view.ui(ui, &mut cx);
        a.view.overlay_ui(ui.ctx(), &mut cx);
        a.route(out);
    }

    /// Applies `command`, and the view's own commands it asks for in turn, as the window would.
    pub fn apply(&mut self, command: V::Own) {
        let mut queue = VecDeque::from([command]);
        while let Some(command) = queue.pop_front() {
            let jobs = Spawner::inline();
            let mut out = Outbox::default();
            self.view.apply_own(
                command,
                &mut Context { session: &self.session, settings: &mut self.settings, jobs: &jobs, out: &mut out },
            );
            queue.extend(self.keep_others(out));
        }
    }

    /// The view's own commands in `out` applied in turn; the rest, and the notice, kept.
    fn route(&mut self, out: Outbox) {
        for own in self.keep_others(out) {
            self.apply(own);
        }
    }

    /// Keeps what `out` asks of others and tells the user; returns the view's own commands in it.
    fn keep_others(&mut self, mut out: Outbox) -> Vec<V::Own> {
        let (commands, notice, _dialogs) = out.take();
        self.said.extend(notice);
        let mut own = Vec::new();
        for command in commands {
            match V::own(command) {
                Ok(c) => own.push(c),
                Err(other) => self.asked.push(other),
            }
        }
        own
    }

    /// What the user was told last.
    pub fn last_said(&self) -> &str {
        self.said.last().map_or("", |n| n.text.as_str())
    }
}

// The five differ only in their view, command and variant.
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
// The tests play a walk's detections on a clock of their own; the default session's clock stands at 0 s, and
// the tracking takes a clock gone back for a new capture and starts afresh.
routed!(
    LocalizeView,
    LocalizeCommand,
    Localize,
    fn logic_alone(&mut self, cx: &mut Context<'_>) {
        self.keep_current(cx);
    }
);
routed!(LightView, LightCommand, Light);
routed!(PhotoView, PhotoCommand, Photos);
