//! The Help window: a short guide ([`GUIDE`]: what the tool does, the beacon formats, the words the window
//! uses), then the keys, a line an action, made from the action table (and the mouse's one trick no key
//! does).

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

/// The guide: sections of a heading and its paragraphs, each a `(term, meaning)` (an empty term for plain
/// text).
pub const GUIDE: &[(&str, &[(&str, &str)])] = &[
    (
        "What lumisurvey does",
        &[(
            "",
            "LED lamps blink their IDs at kHz; a photodiode and amplifier in the microphone jack hear them. \
The Live view shows the signal and decodes the IDs (freeze it, Space, to see every step of the decoding). \
The Survey view tags positions on a floor plan with what was heard there, a fingerprint map saved as a \
.ron file. The Localize view tells where a receiver is from what it hears, against a saved map.",
        )],
    ),
    (
        "Beacon formats",
        &[
            (
                "manchester",
                "on-off keying (OOK) in Manchester code, two chips a bit: a sync of 1 1 1 0 0 0, a 16-bit ID and \
a CRC-8, 54 chips a frame, repeated; written 0x1234.",
            ),
            (
                "nrz-pattern",
                "the paper's beacons: plain on-off keying of one 8 to 64-bit pattern repeated forever, no sync and \
no CRC, known up to rotation; written p:0f3a9c55.",
            ),
            (
                "tone",
                "a 50 % square wave whose frequency (1000 to 8000 Hz, at least 200 Hz apart) is the beacon's \
identity, as in Luxapose; written f:2500.",
            ),
        ],
    ),
    (
        "Words the window uses",
        &[
            (
                "dBFS",
                "decibels relative to the sound card's full scale: 0 dBFS is the largest sample it can \
give, -20 dBFS a tenth of it, -60 dBFS a thousandth.",
            ),
            (
                "swing",
                "a beacon's on level minus its off level, averaged over its good frames, in dBFS (the beacon \
table's Amplitude): the light from that one lamp, unmixed with daylight and other lamps. It is what a \
fingerprint stores.",
            ),
            (
                "chip",
                "one slot of the LED on or off, 1 / chip rate seconds long (0.25 ms at 4000 chips/s). A \
Manchester bit is two chips; a pattern bit is one.",
            ),
            (
                "Eq. 2",
                "the paper decoder's score for where chips start: for each start point, the sum over chip-long \
intervals of how far the count of samples above the mean is from half the interval. The start point \
with the highest score cuts the signal into chips most cleanly.",
            ),
        ],
    ),
];

pub fn ui(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Help").open(open).default_width(560.0).show(ctx, |ui| {
        egui::ScrollArea::vertical().max_height(560.0).show(ui, |ui| {
            guide_ui(ui);
            ui.separator();
            ui.heading("Shortcuts");
            keys_ui(ui);
        });
    });
}

/// The guide's sections, a heading each.
fn guide_ui(ui: &mut egui::Ui) {
    for (heading, paragraphs) in GUIDE {
        ui.heading(*heading);
        for (term, meaning) in *paragraphs {
            if term.is_empty() {
                ui.label(*meaning);
            } else {
                ui.horizontal_wrapped(|ui| {
                    ui.strong(*term);
                    ui.label(*meaning);
                });
            }
        }
        ui.add_space(6.0);
    }
}

/// The keys from the action table, then the mouse.
fn keys_ui(ui: &mut egui::Ui) {
    egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
        let mouse = MOUSE.iter().map(|(keys, what)| ((*keys).to_owned(), *what));
        for (keys, what) in rows().into_iter().chain(mouse) {
            ui.monospace(keys);
            ui.label(what);
            ui.end_row();
        }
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

    #[test]
    fn the_help_window_explains_the_formats_and_the_words_it_uses() {
        let terms: Vec<&str> = GUIDE.iter().flat_map(|(_, p)| p.iter().map(|(term, _)| *term)).collect();
        for wanted in ["manchester", "nrz-pattern", "tone", "dBFS", "swing", "chip", "Eq. 2"] {
            assert!(terms.contains(&wanted), "the guide does not explain {wanted}");
        }
        let mut h = Harness::builder()
            .with_size(egui::vec2(900.0, 900.0))
            .build_ui_state(|ui, open: &mut bool| super::ui(ui.ctx(), open), true);
        h.run_steps(2);
        for (heading, paragraphs) in GUIDE {
            h.get_by_label(heading);
            for (term, meaning) in *paragraphs {
                if !term.is_empty() {
                    h.get_by_label(term);
                }
                assert!(h.query_all_by_label(meaning).next().is_some(), "{meaning} is not shown");
            }
        }
        h.get_by_label("Shortcuts");
    }
}
