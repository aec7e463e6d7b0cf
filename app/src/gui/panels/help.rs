//! The Help window: the keys, a line an action, made from the action table (and the mouse's one trick no
//! key does).

use crate::gui::actions::Action;

/// What the mouse does over the waveform (live, and frozen in the debugger), which no key does.
const MOUSE: &[(&str, &str)] = &[
    ("Wheel", "live: a longer or shorter window; frozen: zoom time around the pointer"),
    ("Shift+wheel, drag", "pan time (live: freeze first and look back)"),
    ("Ctrl+wheel", "zoom the amplitude (double-click: back to following the level)"),
    ("Right-drag", "zoom to the time range dragged over (time only)"),
    ("Double-click", "fit the whole frozen window, cursors left where they were"),
    ("Click / Shift+click", "place cursor A / B on a frozen window; a click on a frame selects it"),
];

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

#[cfg(test)]
mod tests {
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;

    use super::*;

    #[test]
    fn the_help_window_lists_every_key_of_the_table() {
        let keyed: Vec<Action> = Action::all().filter(|a| !a.spec().keys.is_empty()).collect();
        let rows = rows();
        assert_eq!(rows.len(), keyed.len());
        for (row, action) in rows.iter().zip(&keyed) {
            assert_eq!(row, &(action.keys_text().unwrap_or_default(), action.spec().help), "{action:?}");
        }
        let mut h = Harness::new_ui_state(|ui, open: &mut bool| super::ui(ui.ctx(), open), true);
        h.run_steps(2);
        for (keys, what) in rows.iter().map(|(k, w)| (k.as_str(), *w)).chain(MOUSE.iter().copied()) {
            assert!(h.query_all_by_label(keys).next().is_some(), "{keys} is not listed");
            assert!(h.query_all_by_label(what).next().is_some(), "{what} is not listed");
        }
        h.get_by_label("Ctrl+Shift+Z / Ctrl+Y");
    }
}
