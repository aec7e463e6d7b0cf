//! The views the middle of the window shows, one at a time, each in a folder of its own with its state,
//! its commands and its actions (egui's demo app: one struct an app behind a small trait). The window only
//! routes: it hands each view a [`Context`], draws the one shown, and gives each its commands.
//!
//! A new view is a folder here (its struct implementing [`View`], its command and action enums), a variant
//! of [`ViewId`] with an entry in [`ViewId::ALL`], a field of [`Views`], a variant of `Command` and of
//! `Action`; the compiler then names each match that still misses it. Its tests run it alone through
//! `alone.rs`, which takes a line for it.

#[cfg(test)]
pub(crate) mod alone;
pub mod light;
pub mod live;
pub mod localize;
pub mod photos;
pub mod survey;

use egui::{Key, KeyboardShortcut};
use serde::{Deserialize, Serialize};

use crate::gui::actions::{ActionStates, plain};
use crate::gui::context::Context;

/// Which view shows (saved with the settings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize)]
pub enum ViewId {
    /// The live signal (or, frozen, the debugger).
    #[default]
    Live,
    /// The floor plan, for surveying.
    Survey,
    /// Where the receiver is, against a saved survey.
    Localize,
    /// Each lamp's light as the survey's models see it.
    Light,
    /// Rolling-shutter photos through the camera decoder.
    Photos,
}

impl ViewId {
    /// The views in the order of their tabs.
    pub const ALL: [Self; 5] = [Self::Live, Self::Survey, Self::Localize, Self::Light, Self::Photos];

    /// The tab's text.
    pub fn tab(self) -> &'static str {
        match self {
            Self::Live => "Live",
            Self::Survey => "Survey",
            Self::Localize => "Localize",
            Self::Light => "Light field",
            Self::Photos => "Photos",
        }
    }

    /// The View menu's text.
    pub fn menu_text(self) -> &'static str {
        match self {
            Self::Live => "Live signal",
            Self::Survey => "Survey plan",
            Self::Localize => "Localize",
            Self::Light => "Light field",
            Self::Photos => "Rolling-shutter photos",
        }
    }

    /// The Help window's line.
    pub fn help(self) -> &'static str {
        match self {
            Self::Live => "show the live signal",
            Self::Survey => "show the survey plan",
            Self::Localize => "show where the receiver is, against a survey",
            Self::Light => "show each lamp's light as the survey's models see it",
            Self::Photos => "decode rolling-shutter photos, every step drawn",
        }
    }

    /// The key that shows it.
    pub fn keys(self) -> &'static [KeyboardShortcut] {
        match self {
            Self::Live => const { &[plain(Key::F2)] },
            Self::Survey => const { &[plain(Key::F3)] },
            Self::Localize => const { &[plain(Key::F4)] },
            Self::Light => const { &[plain(Key::F6)] },
            Self::Photos => const { &[plain(Key::F7)] },
        }
    }
}

/// What the window asks of every view. Commands are not here: each view applies its own enum, routed by
/// the window's one match.
pub trait View {
    /// Each frame, shown or not, after the session took the capture's news: a tag gathers the frame's
    /// detections, a job's result lands.
    fn logic(&mut self, cx: &mut Context<'_>) {
        let _ = cx;
    }

    /// Draws the middle of the window (and any side panel of the view's own).
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>);

    /// Drawn every frame whichever view shows: a prompt that waits for an answer.
    fn overlay_ui(&mut self, ctx: &egui::Context, cx: &mut Context<'_>) {
        let _ = (ctx, cx);
    }

    /// A prompt is waiting: no key may act on what it is about.
    fn is_modal(&self) -> bool {
        false
    }

    /// The picture is held still (a frozen window): the window need not repaint at the capture's pace.
    fn holds_still(&self) -> bool {
        false
    }

    /// Disables this view's actions that do not apply now, or changes their text.
    fn action_states(&self, states: &mut ActionStates) {
        let _ = states;
    }
}

/// The views' states: the list of views.
#[derive(Debug)]
pub struct Views {
    pub live: live::LiveView,
    pub survey: survey::SurveyView,
    pub localize: localize::LocalizeView,
    pub light: light::LightView,
    pub photos: photos::PhotoView,
}

impl Views {
    pub fn get_mut(&mut self, id: ViewId) -> &mut dyn View {
        match id {
            ViewId::Live => &mut self.live,
            ViewId::Survey => &mut self.survey,
            ViewId::Localize => &mut self.localize,
            ViewId::Light => &mut self.light,
            ViewId::Photos => &mut self.photos,
        }
    }

    /// Every view, in the order of [`ViewId::ALL`].
    pub fn iter(&self) -> impl Iterator<Item = &dyn View> {
        // Taken apart whole: a new field is an error here until it is listed.
        let Self { live, survey, localize, light, photos } = self;
        [live as &dyn View, survey, localize, light, photos].into_iter()
    }

    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut dyn View> {
        let Self { live, survey, localize, light, photos } = self;
        [live as &mut dyn View, survey, localize, light, photos].into_iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gui::context::Outbox;
    use crate::gui::settings::Settings;

    /// `Views::iter` takes the list apart whole, so a new view's field must be listed there; this holds
    /// [`ViewId::ALL`] to the same views.
    #[test]
    fn the_list_of_views_and_their_ids_agree() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-views-{}", std::process::id()));
        let survey = survey::SurveyView::open(&Settings::default(), dir, &mut Outbox::default());
        let views = Views {
            live: live::LiveView::default(),
            survey,
            localize: localize::LocalizeView::default(),
            light: light::LightView::default(),
            photos: photos::PhotoView::default(),
        };
        assert_eq!(views.iter().count(), ViewId::ALL.len(), "a view is missing from ViewId::ALL");
        for (i, id) in ViewId::ALL.iter().enumerate() {
            assert!(!ViewId::ALL[i + 1..].contains(id), "{id:?} twice");
            assert!(!id.tab().is_empty() && !id.keys().is_empty());
        }
    }
}
