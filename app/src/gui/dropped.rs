//! Files dropped on the window open as if chosen: a WAV file becomes the source, a survey (`.ron`) opens in
//! the Survey view (asking first about unsaved changes), a plan image (PNG, JPEG) becomes the shown floor's
//! plan. Several at once open survey first, then plans (into that survey), then the WAV file.

use std::path::{Path, PathBuf};

use crate::gui::command::{AppCommand, Command};
use crate::gui::context::Outbox;
use crate::gui::session::SessionCommand;
use crate::gui::views::ViewId;
use crate::gui::views::survey::SurveyCommand;

/// What a dropped file is, by its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Survey,
    Plan,
    Wav,
}

fn kind(path: &Path) -> Option<Kind> {
    let extension = path.extension()?.to_str()?.to_ascii_lowercase();
    match extension.as_str() {
        "ron" => Some(Kind::Survey),
        "png" | "jpg" | "jpeg" => Some(Kind::Plan),
        "wav" => Some(Kind::Wav),
        _ => None,
    }
}

/// The commands that open `paths`, in the order they should run, and the paths of no kind it opens.
pub fn commands(paths: &[PathBuf]) -> (Vec<Command>, Vec<PathBuf>) {
    let (mut known, mut unknown) = (Vec::new(), Vec::new());
    for path in paths {
        match kind(path) {
            Some(kind) => known.push((kind, path.clone())),
            None => unknown.push(path.clone()),
        }
    }
    known.sort_by_key(|(kind, _)| *kind);
    let mut commands = Vec::new();
    for (kind, path) in known {
        match kind {
            Kind::Survey => {
                commands.push(AppCommand::ShowView(ViewId::Survey).into());
                commands.push(SurveyCommand::Open(path).into());
            }
            Kind::Plan => commands.push(SurveyCommand::DropPlan(path).into()),
            Kind::Wav => commands.push(SessionCommand::LoadWav(path).into()),
        }
    }
    (commands, unknown)
}

/// Asks for what opens the files dropped this frame (or says which cannot be opened).
pub fn ask(dropped: &[egui::DroppedFileHandle], out: &mut Outbox) {
    if dropped.is_empty() {
        return;
    }
    let paths: Vec<PathBuf> = dropped.iter().map(|f| f.path().to_owned()).collect();
    let (commands, unknown) = commands(&paths);
    if let Some(first) = unknown.first() {
        out.warn(format!(
            "lumisurvey opens WAV files, surveys (.ron) and plan images (PNG, JPEG), not this: {}",
            first.display()
        ));
    }
    out.extend(commands);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_files_open_survey_first_then_plans_then_the_wav() {
        let paths = ["take.WAV", "plan.jpeg", "office.ron"].map(PathBuf::from);
        let (commands, unknown) = commands(&paths);
        assert!(unknown.is_empty());
        assert_eq!(
            commands,
            vec![
                AppCommand::ShowView(ViewId::Survey).into(),
                SurveyCommand::Open("office.ron".into()).into(),
                SurveyCommand::DropPlan("plan.jpeg".into()).into(),
                SessionCommand::LoadWav("take.WAV".into()).into(),
            ]
        );
        let (none, unknown) = super::commands(&[PathBuf::from("notes.txt")]);
        assert_eq!((none, unknown), (vec![], vec![PathBuf::from("notes.txt")]));
    }
}
