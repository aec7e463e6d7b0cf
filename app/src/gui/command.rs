//! What a panel, a view, a menu or a key asks the window to do, nested by who does it: the window itself,
//! the session, or one view. [`crate::gui::LumiApp::apply`] routes them by one exhaustive match, so a new
//! view's variant here is not forgotten there.

use crate::gui::session::SessionCommand;
use crate::gui::views::ViewId;
use crate::gui::views::light::LightCommand;
use crate::gui::views::live::LiveCommand;
use crate::gui::views::localize::LocalizeCommand;
use crate::gui::views::photos::PhotoCommand;
use crate::gui::views::survey::SurveyCommand;

#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum Command {
    App(AppCommand),
    Session(SessionCommand),
    Live(LiveCommand),
    Survey(SurveyCommand),
    Localize(LocalizeCommand),
    Light(LightCommand),
    Photos(PhotoCommand),
}

/// What the window does itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AppCommand {
    ShowView(ViewId),
    /// The Help window with the list of keys.
    ShowHelp,
    /// Show or hide the source panel.
    ToggleSourcePanel,
    /// Asks the window to close; a view may hold it (unsaved work).
    Close,
}

impl From<AppCommand> for Command {
    fn from(c: AppCommand) -> Self {
        Self::App(c)
    }
}

impl From<SessionCommand> for Command {
    fn from(c: SessionCommand) -> Self {
        Self::Session(c)
    }
}

impl From<LiveCommand> for Command {
    fn from(c: LiveCommand) -> Self {
        Self::Live(c)
    }
}

impl From<SurveyCommand> for Command {
    fn from(c: SurveyCommand) -> Self {
        Self::Survey(c)
    }
}

impl From<LocalizeCommand> for Command {
    fn from(c: LocalizeCommand) -> Self {
        Self::Localize(c)
    }
}

impl From<LightCommand> for Command {
    fn from(c: LightCommand) -> Self {
        Self::Light(c)
    }
}

impl From<PhotoCommand> for Command {
    fn from(c: PhotoCommand) -> Self {
        Self::Photos(c)
    }
}
