//! What a view is handed, instead of `&LumiApp` or a long list of parameters (rerun's `ViewerContext`): the
//! session to read, the saved settings, where to start slow work, and an outbox for what it asks of the
//! window. The window applies the outbox after the view is done: the commands, the message for the status
//! bar, the file dialog.

use crate::gui::command::Command;
use crate::gui::dialog::FileDialog;
use crate::gui::jobs::Spawner;
use crate::gui::session::Session;
use crate::gui::settings::Settings;

/// A view's context, for drawing and for applying its commands alike.
#[derive(Debug)]
pub struct Context<'a> {
    pub session: &'a Session,
    pub settings: &'a mut Settings,
    pub jobs: &'a Spawner,
    pub out: &'a mut Outbox,
}

/// A message for the user: what was saved where, or what went wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Notice {
    pub text: String,
    pub is_error: bool,
}

/// What a view (or the session) asks of the window.
#[derive(Debug, Default)]
pub struct Outbox {
    commands: Vec<Command>,
    notice: Option<Notice>,
    dialogs: Vec<FileDialog>,
}

impl Outbox {
    /// Asks for `command`, applied after drawing (or after the command being applied).
    pub fn ask(&mut self, command: impl Into<Command>) {
        self.commands.push(command.into());
    }

    /// Asks for each of `commands` (none, for an empty `Option`).
    pub fn extend<C: Into<Command>>(&mut self, commands: impl IntoIterator<Item = C>) {
        self.commands.extend(commands.into_iter().map(Into::into));
    }

    /// Tells the user something that went well.
    pub fn say(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice { text: text.into(), is_error: false });
    }

    /// Tells the user what went wrong.
    pub fn warn(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice { text: text.into(), is_error: true });
    }

    /// Opens a file dialog (in place of any open one).
    pub fn choose(&mut self, dialog: FileDialog) {
        self.dialogs.push(dialog);
    }

    /// Everything asked, for the window to act on.
    pub fn take(&mut self) -> (Vec<Command>, Option<Notice>, Vec<FileDialog>) {
        (std::mem::take(&mut self.commands), self.notice.take(), std::mem::take(&mut self.dialogs))
    }
}
