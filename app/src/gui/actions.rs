//! One table of the window's actions, as rerun's `UICommand`: each action has its menu text, what it does
//! (the tooltip and the Help window's line), its keys, its place in the menus and the command it sends. The
//! menus, the key handling and the Help window are all made from this table, so they cannot disagree.
//!
//! The actions nest by owner as the commands do: the window's here, the session's and each view's beside
//! their commands, each with its `ALL` and an exhaustive `spec`. [`Action::all`] is the whole table.
//!
//! Keys: a shortcut with Ctrl (Cmd on a Mac) works in every view, and so do the window's and the session's
//! plain keys (F2, F5); a view's plain keys work only while that view shows and no text field has the
//! keyboard. Shortcuts with more modifiers are tried first: egui ignores an extra Shift, so Ctrl+Shift+Z must
//! not be taken for Ctrl+Z. An owner may disable an action or change its text for now ([`ActionStates`]); a
//! disabled action's key is left to the widgets.

use std::collections::BTreeMap;

use egui::{Key, KeyboardShortcut, Modifiers};

use crate::gui::command::{AppCommand, Command};
use crate::gui::session::SessionAction;
use crate::gui::views::ViewId;
use crate::gui::views::light::LightAction;
use crate::gui::views::live::LiveAction;
use crate::gui::views::localize::LocalizeAction;
use crate::gui::views::photos::PhotoAction;
use crate::gui::views::survey::SurveyAction;

/// Every action, by owner. A new view's actions are a variant here (the compiler then asks for it in
/// `spec` and `scope`) and their list in [`Action::all`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Action {
    Window(WindowAction),
    Session(SessionAction),
    Live(LiveAction),
    Survey(SurveyAction),
    Localize(LocalizeAction),
    Light(LightAction),
    Photos(PhotoAction),
}

/// The window's own actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum WindowAction {
    ShowView(ViewId),
    ToggleSourcePanel,
    ShowHelp,
    Quit,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Menu {
    File,
    Edit,
    View,
    Help,
}

/// Where a key works.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    Everywhere,
    /// While this view shows and nothing is being typed.
    View(ViewId),
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The menu item's text.
    pub text: &'static str,
    /// What it does, for its tooltip and the Help window.
    pub help: &'static str,
    /// The first is the one the menu shows.
    pub keys: &'static [KeyboardShortcut],
    /// The menu it is in and its place there: items are in the order of their places, and a line parts
    /// the tens.
    pub menu: Option<(Menu, u8)>,
    pub command: Command,
}

impl Spec {
    pub fn new(text: &'static str, help: &'static str, command: impl Into<Command>) -> Self {
        Self { text, help, keys: &[], menu: None, command: command.into() }
    }

    pub fn keys(self, keys: &'static [KeyboardShortcut]) -> Self {
        Self { keys, ..self }
    }

    pub fn in_menu(self, menu: Menu, place: u8) -> Self {
        Self { menu: Some((menu, place)), ..self }
    }
}

pub const fn ctrl(key: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(Modifiers::COMMAND, key)
}

pub const fn ctrl_shift(key: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), key)
}

pub const fn plain(key: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(Modifiers::NONE, key)
}

impl WindowAction {
    /// A view shown by each key of [`ViewId::ALL`], then the source panel, Help and Quit.
    pub fn all() -> impl Iterator<Item = Self> {
        ViewId::ALL.into_iter().map(Self::ShowView).chain([Self::ToggleSourcePanel, Self::ShowHelp, Self::Quit])
    }

    pub fn spec(self) -> Spec {
        match self {
            Self::ShowView(view) => Spec::new(view.menu_text(), view.help(), AppCommand::ShowView(view))
                .keys(view.keys())
                .in_menu(Menu::View, 0),
            Self::ToggleSourcePanel => Spec::new(
                "Source panel",
                "show or hide the source panel (a window under 1200 points wide starts without it)",
                AppCommand::ToggleSourcePanel,
            )
            .keys(const { &[plain(Key::F9)] })
            .in_menu(Menu::View, 25),
            Self::ShowHelp => {
                Spec::new("Guide and shortcuts", "explain the window and list the keys", AppCommand::ShowHelp)
                    .in_menu(Menu::Help, 0)
            }
            Self::Quit => Spec::new("Quit", "close the window, asking first about unsaved work", AppCommand::Close)
                .in_menu(Menu::File, 30),
        }
    }
}

impl Action {
    /// The whole table: the window's actions, the session's, then each view's.
    pub fn all() -> impl Iterator<Item = Self> {
        let window = WindowAction::all().map(Self::Window);
        let session = SessionAction::ALL.iter().copied().map(Self::Session);
        let live = LiveAction::ALL.iter().copied().map(Self::Live);
        let survey = SurveyAction::ALL.iter().copied().map(Self::Survey);
        let localize = LocalizeAction::ALL.iter().copied().map(Self::Localize);
        let light = LightAction::ALL.iter().copied().map(Self::Light);
        let photos = PhotoAction::ALL.iter().copied().map(Self::Photos);
        window.chain(session).chain(live).chain(survey).chain(localize).chain(light).chain(photos)
    }

    pub fn spec(self) -> Spec {
        match self {
            Self::Window(a) => a.spec(),
            Self::Session(a) => a.spec(),
            Self::Live(a) => a.spec(),
            Self::Survey(a) => a.spec(),
            Self::Localize(a) => a.spec(),
            Self::Light(a) => a.spec(),
            Self::Photos(a) => a.spec(),
        }
    }

    /// Where `key` of this action works.
    pub fn scope(self, key: &KeyboardShortcut) -> Scope {
        let view = match self {
            Self::Window(_) | Self::Session(_) => None,
            Self::Live(_) => Some(ViewId::Live),
            Self::Survey(_) => Some(ViewId::Survey),
            Self::Localize(_) => Some(ViewId::Localize),
            Self::Light(_) => Some(ViewId::Light),
            Self::Photos(_) => Some(ViewId::Photos),
        };
        match view {
            Some(view) if key.modifiers.is_none() => Scope::View(view),
            _ => Scope::Everywhere,
        }
    }

    /// Its keys as the menu and the Help window write them: `Ctrl+Shift+Z / Ctrl+Y`.
    pub fn keys_text(self) -> Option<String> {
        let keys = self.spec().keys;
        (!keys.is_empty()).then(|| keys.iter().map(key_text).collect::<Vec<_>>().join(" / "))
    }

    /// A button's tooltip: the keys, then what it does.
    pub fn hover_text(self) -> String {
        let help = self.spec().help;
        match self.keys_text() {
            Some(keys) => format!("{keys}: {help}"),
            None => help.to_owned(),
        }
    }
}

/// `Ctrl+S`, `Space`, `+`.
pub fn key_text(key: &KeyboardShortcut) -> String {
    let mut text = egui::ModifierNames::NAMES.format(&key.modifiers, cfg!(target_os = "macos"));
    if !text.is_empty() {
        text.push('+');
    }
    text.push_str(match key.logical_key {
        Key::Plus => "+",
        Key::Minus => "-",
        Key::Equals => "=",
        Key::Escape => "Esc",
        other => other.name(),
    });
    text
}

/// How an action stands now, where it differs from the table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    pub disabled: bool,
    /// In place of the table's text (Resume for Freeze).
    pub text: Option<String>,
    pub hover: Option<String>,
    /// Shown as a radio button, checked or not.
    pub checked: Option<bool>,
}

/// How the actions stand this frame, as their owners say.
#[derive(Debug, Default)]
pub struct ActionStates(BTreeMap<Action, State>);

impl ActionStates {
    pub fn get(&self, action: Action) -> State {
        self.0.get(&action).cloned().unwrap_or_default()
    }

    pub fn is_enabled(&self, action: Action) -> bool {
        self.0.get(&action).is_none_or(|s| !s.disabled)
    }

    pub fn enable_if(&mut self, action: impl Into<Action>, enabled: bool) {
        self.0.entry(action.into()).or_default().disabled = !enabled;
    }

    pub fn set_text(&mut self, action: impl Into<Action>, text: impl Into<String>) {
        self.0.entry(action.into()).or_default().text = Some(text.into());
    }

    pub fn set_hover(&mut self, action: impl Into<Action>, hover: impl Into<String>) {
        self.0.entry(action.into()).or_default().hover = Some(hover.into());
    }

    pub fn set_checked(&mut self, action: impl Into<Action>, checked: bool) {
        self.0.entry(action.into()).or_default().checked = Some(checked);
    }
}

impl From<WindowAction> for Action {
    fn from(a: WindowAction) -> Self {
        Self::Window(a)
    }
}

impl From<SessionAction> for Action {
    fn from(a: SessionAction) -> Self {
        Self::Session(a)
    }
}

impl From<LiveAction> for Action {
    fn from(a: LiveAction) -> Self {
        Self::Live(a)
    }
}

impl From<LocalizeAction> for Action {
    fn from(a: LocalizeAction) -> Self {
        Self::Localize(a)
    }
}

impl From<LightAction> for Action {
    fn from(a: LightAction) -> Self {
        Self::Light(a)
    }
}

impl From<PhotoAction> for Action {
    fn from(a: PhotoAction) -> Self {
        Self::Photos(a)
    }
}

impl From<SurveyAction> for Action {
    fn from(a: SurveyAction) -> Self {
        Self::Survey(a)
    }
}

/// The commands the keys pressed this frame give, while `shown` shows.
pub fn commands_from_keys(ctx: &egui::Context, shown: ViewId, states: &ActionStates) -> Vec<Command> {
    let typing = ctx.memory(|m| m.focused().is_some());
    let mut keyed: Vec<(KeyboardShortcut, Action)> = Action::all()
        .filter(|a| states.is_enabled(*a))
        .flat_map(|a| a.spec().keys.iter().map(move |k| (*k, a)))
        .filter(|(k, a)| match a.scope(k) {
            Scope::Everywhere => true,
            Scope::View(view) => view == shown && !typing,
        })
        .collect();
    // The most specific first; a stable sort keeps the table's order otherwise.
    keyed.sort_by_key(|(k, _)| std::cmp::Reverse(modifier_count(k.modifiers)));
    let mut fired: Vec<Action> = Vec::new();
    ctx.input_mut(|i| {
        for (key, action) in keyed {
            if !fired.contains(&action) && i.consume_shortcut(&key) {
                fired.push(action);
            }
        }
    });
    fired.into_iter().map(|a| a.spec().command).collect()
}

fn modifier_count(m: Modifiers) -> usize {
    [m.alt, m.ctrl || m.command || m.mac_cmd, m.shift].into_iter().filter(|&on| on).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gui::views::live::LiveCommand;
    use crate::gui::views::survey::SurveyCommand;

    #[test]
    fn every_key_is_unique_where_it_works() {
        let keyed: Vec<(KeyboardShortcut, Action)> =
            Action::all().flat_map(|a| a.spec().keys.iter().map(move |k| (*k, a))).collect();
        assert!(keyed.len() >= 25, "{keyed:?}");
        for (i, (key, action)) in keyed.iter().enumerate() {
            for (other_key, other) in &keyed[i + 1..] {
                let overlap = match (action.scope(key), other.scope(other_key)) {
                    (Scope::View(a), Scope::View(b)) => a == b,
                    _ => true,
                };
                assert!(!(overlap && key == other_key), "{} is both {action:?} and {other:?}", key_text(key));
            }
        }
    }

    #[test]
    fn every_action_is_in_the_table_once_and_every_view_has_its_key() {
        let all: Vec<Action> = Action::all().collect();
        for (i, a) in all.iter().enumerate() {
            assert!(!all[i + 1..].contains(a), "{a:?} twice");
        }
        for view in ViewId::ALL {
            let show = Action::Window(WindowAction::ShowView(view));
            assert!(all.contains(&show), "{view:?} has no ShowView");
            assert_eq!(show.spec().command, Command::App(AppCommand::ShowView(view)));
            assert!(show.keys_text().is_some(), "{view:?} has no key");
        }
    }

    #[test]
    fn keys_are_written_as_the_menus_show_them() {
        let redo = Action::Survey(SurveyAction::Redo);
        assert_eq!(redo.keys_text().as_deref(), Some("Ctrl+Shift+Z / Ctrl+Y"));
        assert_eq!(redo.hover_text(), "Ctrl+Shift+Z / Ctrl+Y: redo the edit undone");
        assert_eq!(Action::Live(LiveAction::LongerWindow).keys_text().as_deref(), Some("+ / ="));
        assert_eq!(Action::Window(WindowAction::Quit).keys_text(), None);
    }

    #[test]
    fn a_views_plain_keys_are_its_own_and_the_rest_work_everywhere() {
        let space = Action::Live(LiveAction::FreezeOrResume);
        assert_eq!(space.scope(&plain(Key::Space)), Scope::View(ViewId::Live));
        let save = Action::Survey(SurveyAction::SaveSurvey);
        assert_eq!(save.scope(&ctrl(Key::S)), Scope::Everywhere);
        let f5 = Action::Session(SessionAction::Restart);
        assert_eq!(f5.scope(&plain(Key::F5)), Scope::Everywhere);
    }

    /// A frame's worth of keys: what the window would make of them.
    struct Keys {
        shown: ViewId,
        typing: bool,
        states: ActionStates,
        commands: Vec<Command>,
        text: String,
        /// Escape was still there after the actions took theirs.
        escape_left: bool,
    }

    fn keys_frame(ui: &mut egui::Ui, k: &mut Keys) {
        let label = ui.label("Notes");
        let field = ui.text_edit_singleline(&mut k.text).labelled_by(label.id);
        if k.typing {
            field.request_focus();
        }
        k.commands.extend(commands_from_keys(ui.ctx(), k.shown, &k.states));
        k.escape_left |= ui.input(|i| i.key_pressed(Key::Escape));
    }

    /// What `key` pressed with `modifiers` gives while `shown` shows (a text field focused, if `typing`):
    /// the commands, and whether the key was left for the widgets.
    fn press(
        key: Key,
        modifiers: Modifiers,
        shown: ViewId,
        typing: bool,
        states: ActionStates,
    ) -> (Vec<Command>, bool) {
        let keys = Keys { shown, typing, states, commands: Vec::new(), text: String::new(), escape_left: false };
        let mut h = egui_kittest::Harness::new_ui_state(keys_frame, keys);
        h.run_steps(1);
        h.key_press_modifiers(modifiers, key);
        h.run_steps(1);
        (std::mem::take(&mut h.state_mut().commands), h.state().escape_left)
    }

    fn pressed(key: Key, modifiers: Modifiers, shown: ViewId, typing: bool) -> Vec<Command> {
        press(key, modifiers, shown, typing, ActionStates::default()).0
    }

    #[test]
    fn keys_give_their_commands_the_most_specific_first() {
        let shift = Modifiers::COMMAND | Modifiers::SHIFT;
        assert_eq!(pressed(Key::Z, shift, ViewId::Live, false), [Command::Survey(SurveyCommand::Redo)]);
        assert_eq!(pressed(Key::Z, Modifiers::COMMAND, ViewId::Live, false), [Command::Survey(SurveyCommand::Undo)]);
        assert_eq!(pressed(Key::O, shift, ViewId::Survey, false), [Command::Survey(SurveyCommand::ChooseOpen)]);
        let f3 = [Command::App(AppCommand::ShowView(ViewId::Survey))];
        assert_eq!(pressed(Key::F3, Modifiers::NONE, ViewId::Live, true), f3);
        let space = [Command::Live(LiveCommand::FreezeOrResume)];
        assert_eq!(pressed(Key::Space, Modifiers::NONE, ViewId::Live, false), space);
        assert!(pressed(Key::Space, Modifiers::NONE, ViewId::Survey, false).is_empty(), "a live key, not the survey's");
        assert!(pressed(Key::Space, Modifiers::NONE, ViewId::Live, true).is_empty(), "a space typed into a field");
    }

    #[test]
    fn a_disabled_action_leaves_its_key_alone() {
        let mut states = ActionStates::default();
        states.enable_if(SurveyAction::DiscardTag, false);
        let (commands, left) = press(Key::Escape, Modifiers::NONE, ViewId::Survey, false, states);
        assert!(commands.is_empty() && left, "Esc is still there for a popup to close on");
        let (commands, left) = press(Key::Escape, Modifiers::NONE, ViewId::Survey, false, ActionStates::default());
        assert_eq!(commands, [Command::Survey(SurveyCommand::DiscardTag)]);
        assert!(!left, "taken by Discard");
    }
}
