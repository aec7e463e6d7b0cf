//! The Help window: the keys, a line an action, made from the action table (and the mouse's one trick no
//! key does).

use crate::gui::actions::Action;

/// What the mouse does that no key does.
const MOUSE: &[(&str, &str)] = &[("Click / Shift+click", "place cursor A / B on a frozen window")];

/// The Help window's rows: each action with keys, its keys and what it does, in the table's order.
pub fn rows() -> Vec<(String, &'static str)> {
    Action::all().filter_map(|a| Some((a.keys_text()?, a.spec().help))).collect()
}

pub fn ui(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Shortcuts").open(open).show(ctx, |ui| {
        egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
            let mouse = MOUSE.iter().map(|(keys, what)| ((*keys).to_owned(), *what));
            for (keys, what) in rows().into_iter().chain(mouse) {
                ui.monospace(keys);
                ui.label(what);
                ui.end_row();
            }
        });
    });
}
