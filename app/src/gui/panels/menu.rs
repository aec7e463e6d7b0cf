//! The menu bar, made from the action table: each menu lists the actions placed in it, in the order of
//! their places, with a line between the tens; an item's text, shortcut and tooltip are the table's (or its
//! owner's for now). The few items that are lists rather than actions (the recent surveys, the themes) sit
//! beside what they belong with. Then the views' tabs.

use crate::gui::actions::{Action, ActionStates, Menu, key_text};
use crate::gui::context::Outbox;
use crate::gui::settings::Settings;
use crate::gui::theme::Theme;
use crate::gui::views::ViewId;
use crate::gui::views::survey::{SurveyAction, SurveyCommand};

pub fn ui(ui: &mut egui::Ui, states: &ActionStates, settings: &mut Settings, out: &mut Outbox) {
    for (menu, title) in [(Menu::File, "File"), (Menu::Edit, "Edit"), (Menu::View, "View"), (Menu::Help, "Help")] {
        ui.menu_button(title, |ui| menu_ui(ui, menu, states, settings, out));
    }
    ui.separator();
    for view in ViewId::ALL {
        ui.selectable_value(&mut settings.view, view, view.tab());
    }
}

/// The actions of `menu`, in order, in groups.
pub fn items(menu: Menu) -> Vec<Action> {
    let mut placed: Vec<(u8, Action)> =
        Action::all().filter_map(|a| a.spec().menu.filter(|(m, _)| *m == menu).map(|(_, place)| (place, a))).collect();
    placed.sort_by_key(|(place, _)| *place);
    placed.into_iter().map(|(_, a)| a).collect()
}

fn menu_ui(ui: &mut egui::Ui, menu: Menu, states: &ActionStates, settings: &mut Settings, out: &mut Outbox) {
    let mut group = None;
    for action in items(menu) {
        let place = action.spec().menu.map_or(0, |(_, place)| place / 10);
        if group.is_some_and(|g| g != place) {
            ui.separator();
        }
        group = Some(place);
        item_ui(ui, action, states, out);
        if action == Action::Survey(SurveyAction::OpenSurvey) {
            ui.menu_button("Open recent", |ui| recent_ui(ui, settings, out));
        }
    }
    match menu {
        Menu::View => {
            ui.separator();
            for theme in Theme::ALL {
                ui.radio_value(&mut settings.theme, theme, theme.label());
            }
        }
        Menu::Help => {
            ui.label(concat!("lumisurvey ", env!("CARGO_PKG_VERSION")));
        }
        Menu::File | Menu::Edit => {}
    }
}

fn item_ui(ui: &mut egui::Ui, action: Action, states: &ActionStates, out: &mut Outbox) {
    let spec = action.spec();
    let state = states.get(action);
    let text = state.text.unwrap_or_else(|| spec.text.to_owned());
    let response = match (state.checked, spec.keys.first()) {
        (Some(checked), Some(key)) => ui.radio(checked, format!("{text} ({})", key_text(key))),
        (Some(checked), None) => ui.radio(checked, text),
        (None, Some(key)) => ui.add_enabled(!state.disabled, egui::Button::new(text).shortcut_text(key_text(key))),
        (None, None) => ui.add_enabled(!state.disabled, egui::Button::new(text)),
    };
    if response.on_hover_text(state.hover.as_deref().unwrap_or(spec.help)).clicked() {
        out.ask(spec.command);
    }
}

fn recent_ui(ui: &mut egui::Ui, settings: &Settings, out: &mut Outbox) {
    if settings.recent_surveys.is_empty() {
        ui.label("None yet.");
    }
    for path in &settings.recent_surveys {
        if ui.button(path.display().to_string()).clicked() {
            out.ask(SurveyCommand::Open(path.clone()));
        }
    }
}
