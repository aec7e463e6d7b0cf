//! Files dropped on the window open as if chosen: a WAV file becomes the source, a survey (`.ron`) opens in
//! the Survey view (asking first about unsaved changes). An image (PNG, JPEG) dropped on the Survey view, or
//! with a survey, becomes the shown floor's plan; elsewhere it is a photo for the Photos view (several fill
//! its table). Several at once open survey first, then plans (into that survey) or photos, then the WAV file.

use std::path::{Path, PathBuf};

use crate::gui::command::{AppCommand, Command};
use crate::gui::context::Outbox;
use crate::gui::session::SessionCommand;
use crate::gui::views::ViewId;
use crate::gui::views::photos::PhotoCommand;
use crate::gui::views::survey::SurveyCommand;

/// What a dropped file is, by its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Survey,
    Image,
    Wav,
}

fn kind(path: &Path) -> Option<Kind> {
    let extension = path.extension()?.to_str()?.to_ascii_lowercase();
    match extension.as_str() {
        "ron" => Some(Kind::Survey),
        "png" | "jpg" | "jpeg" => Some(Kind::Image),
        "wav" => Some(Kind::Wav),
        _ => None,
    }
}

/// The commands that open `paths` dropped on the `shown` view, in the order they should run, and the
/// paths of no kind it opens.
pub fn commands(paths: &[PathBuf], shown: ViewId) -> (Vec<Command>, Vec<PathBuf>) {
    let (mut known, mut unknown) = (Vec::new(), Vec::new());
    for path in paths {
        match kind(path) {
            Some(kind) => known.push((kind, path.clone())),
            None => unknown.push(path.clone()),
        }
    }
    known.sort_by_key(|(kind, _)| *kind);
    let plans = shown == ViewId::Survey || known.iter().any(|(kind, _)| *kind == Kind::Survey);
    let (mut commands, mut photos) = (Vec::new(), Vec::new());
    for (kind, path) in known {
        match kind {
            Kind::Survey => {
                commands.push(AppCommand::ShowView(ViewId::Survey).into());
                commands.push(SurveyCommand::Open(path).into());
            }
            Kind::Image if plans => commands.push(SurveyCommand::DropPlan(path).into()),
            Kind::Image => photos.push(path),
            Kind::Wav => commands.push(SessionCommand::LoadWav(path).into()),
        }
    }
    match photos.len() {
        0 => {}
        1 => commands.insert(0, PhotoCommand::Open(photos[0].clone()).into()),
        _ => commands.insert(0, PhotoCommand::OpenMany(photos).into()),
    }
    if commands.first().is_some_and(|c| matches!(c, Command::Photos(_))) {
        commands.insert(0, AppCommand::ShowView(ViewId::Photos).into());
    }
    (commands, unknown)
}

/// Asks for what opens the files dropped this frame (or says which cannot be opened).
pub fn ask(dropped: &[egui::DroppedFileHandle], shown: ViewId, out: &mut Outbox) {
    if dropped.is_empty() {
        return;
    }
    let paths: Vec<PathBuf> = dropped.iter().map(|f| f.path().to_owned()).collect();
    let (commands, unknown) = commands(&paths, shown);
    if let Some(first) = unknown.first() {
        out.warn(format!(
            "lumisurvey opens WAV files, surveys (.ron), plans and photos (PNG, JPEG), not this: {}",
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
        let (commands, unknown) = commands(&paths, ViewId::Live);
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
        let (none, unknown) = super::commands(&[PathBuf::from("notes.txt")], ViewId::Live);
        assert_eq!((none, unknown), (vec![], vec![PathBuf::from("notes.txt")]));
    }

    #[test]
    fn images_dropped_away_from_the_survey_view_are_photos() {
        let one = [PathBuf::from("lamp.jpg")];
        let (asked, _) = commands(&one, ViewId::Live);
        assert_eq!(
            asked,
            vec![AppCommand::ShowView(ViewId::Photos).into(), PhotoCommand::Open("lamp.jpg".into()).into()]
        );
        let (on_plan, _) = commands(&one, ViewId::Survey);
        assert_eq!(on_plan, vec![SurveyCommand::DropPlan("lamp.jpg".into()).into()]);
        let several = ["b.png", "take.wav", "a.PNG"].map(PathBuf::from);
        let (asked, _) = commands(&several, ViewId::Photos);
        assert_eq!(
            asked,
            vec![
                AppCommand::ShowView(ViewId::Photos).into(),
                PhotoCommand::OpenMany(vec!["b.png".into(), "a.PNG".into()]).into(),
                SessionCommand::LoadWav("take.wav".into()).into(),
            ]
        );
    }
}
