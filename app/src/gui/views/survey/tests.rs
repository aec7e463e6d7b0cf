//! The survey view alone, over a small survey made here (one floor, two lamps, nine fingerprints) and a
//! canned session with no capture; jobs run as they start. Nothing waits on a clock.

use std::path::PathBuf;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use lumisurvey_core::audio::Detection;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::{Fingerprint, Floor, Heard, PlanTransform, Survey, SurveyBeacon};

use super::document::Document;
use super::{SurveyAction, SurveyCommand, SurveyView};
use crate::gui::actions::{Action, ActionStates};
use crate::gui::command::Command;
use crate::gui::context::{Context, Outbox};
use crate::gui::jobs::Spawner;
use crate::gui::session::Session;
use crate::gui::session::data::{BeaconTable, Window};
use crate::gui::settings::Settings;
use crate::gui::views::View;

const LAMP_A: BeaconId = BeaconId::Manchester(0x0001);
const LAMP_B: BeaconId = BeaconId::Manchester(0x0002);
/// Heard by the session but not in the survey.
const STRANGER: BeaconId = BeaconId::Manchester(0x00ff);

struct Alone {
    view: SurveyView,
    session: Session,
    settings: Settings,
    asked: Vec<Command>,
}

/// A 10 x 8 m floor (a 500 x 400 px plan at 50 px/m, no image), lamps A and B, and a 3 x 3 grid of
/// fingerprints hearing A from -20 dBFS (near it) to -40 dBFS.
fn small_survey() -> Survey {
    let mut survey = Survey::new("small");
    survey.floors.push(Floor {
        id: "0".into(),
        name: "ground".into(),
        height_m: 0.0,
        plan: None,
        plan_from_floor: PlanTransform { origin_px: (0.0, 400.0), scale_px_per_m: 50.0, rotation_deg: 0.0 },
        plan_size_px: Some((500, 400)),
    });
    for (id, label, x_m) in [(LAMP_A, "lamp A", 2.0), (LAMP_B, "lamp B", 8.0)] {
        let mut b = SurveyBeacon::new(id);
        b.label = label.into();
        b.position_m = Some((x_m, 4.0, 3.0));
        b.floor = Some("0".into());
        survey.beacons.push(b);
    }
    for (i, (x_m, y_m)) in [2.0, 5.0, 8.0].into_iter().flat_map(|x| [2.0, 4.0, 6.0].map(|y| (x, y))).enumerate() {
        let mean_dbfs = -20.0 - 2.5 * i as f64;
        let heard = vec![Heard { id: LAMP_A, mean_dbfs, std_db: 0.5, frames_ok: 20, frames_bad: 0 }];
        survey.fingerprints.push(Fingerprint::new((x_m, y_m, 0.8), "0", heard));
    }
    survey
}

fn data_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumisurvey-survey-view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One frame as the window runs it: the view's logic, drawing and prompts, then its own commands applied.
fn frame(ui: &mut egui::Ui, a: &mut Alone) {
    let jobs = Spawner::inline();
    let mut out = Outbox::default();
    let mut cx = Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out };
    a.view.logic(&mut cx);
    a.view.ui(ui, &mut cx);
    a.view.overlay_ui(ui.ctx(), &mut cx);
    let (commands, _, _) = out.take();
    for command in commands {
        match command {
            Command::Survey(c) => {
                let mut out = Outbox::default();
                a.view.apply(
                    c,
                    &mut Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out },
                );
                a.asked.extend(out.take().0);
            }
            Command::App(_) | Command::Session(_) | Command::Live(_) | Command::Localize(_) => a.asked.push(command),
        }
    }
}

fn harness(name: &str) -> Harness<'static, Alone> {
    let dir = data_dir(name);
    let mut settings = Settings::default();
    let mut view = SurveyView::open(&settings, dir.clone(), &mut Outbox::default());
    view.replace_document(Document::new(small_survey(), None, dir), &mut settings);
    let mut table = BeaconTable::default();
    let heard =
        Detection { id: STRANGER, t_s: 0.5, amplitude: 0.05, crc_ok: true, confidence: 1.0, chip_rate_hz: 4000.0 };
    table.add(&heard);
    let session = Session::canned(Window::default(), table);
    Harness::new_ui_state(frame, Alone { view, session, settings, asked: Vec::new() })
}

#[test]
fn the_panel_shows_the_survey_its_beacons_and_the_heatmap_of_the_first() {
    let mut h = harness("panel");
    h.run_steps(3);
    h.get_by_label("small (no file)");
    h.get_by_label("9 fingerprints, 2 beacons, 1 floor");
    h.get_by_label("0x0001");
    h.get_by_label("(2.0, 4.0, 3.0)");
    // The heatmap of lamp A, the first beacon, worked out by its job: the legend reads its range.
    h.get_by_label("Strength -40 to -20 dBFS (dark to bright)");
    h.get_by_label_contains("% of the floor is sparse (grey)");
    // Nothing captures here: tagging waits for a capture.
    assert!(h.get_by_role_and_label(Role::Button, "Tag here").accesskit_node().is_disabled());
}

#[test]
fn a_heard_beacon_is_added_and_undone_and_the_undo_says_what() {
    let mut h = harness("add");
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Add 0x00ff").click();
    h.run_steps(2);
    let survey = &h.state().view.doc().survey;
    assert_eq!(survey.beacons.len(), 3);
    assert_eq!(survey.beacon(STRANGER).and_then(|b| b.rate_hz), Some(4000.0), "at the rate it was heard");
    assert!(h.query_by_label("Add 0x00ff").is_none());

    let mut states = ActionStates::default();
    h.state().view.action_states(&mut states);
    assert_eq!(states.get(Action::Survey(SurveyAction::Undo)).text.as_deref(), Some("Undo add beacon 0x00ff"));
    assert!(!states.is_enabled(Action::Survey(SurveyAction::Redo)));
    assert!(!states.is_enabled(Action::Survey(SurveyAction::AcceptTag)), "no tag to accept");

    let a = h.state_mut();
    let mut cx = Context {
        session: &a.session,
        settings: &mut a.settings,
        jobs: &Spawner::inline(),
        out: &mut Outbox::default(),
    };
    a.view.apply(SurveyCommand::Undo, &mut cx);
    h.run_steps(2);
    assert_eq!(h.state().view.doc().survey.beacons.len(), 2);
    h.get_by_role_and_label(Role::Button, "Add 0x00ff");
}

#[test]
fn a_click_on_a_dot_selects_its_fingerprint_and_a_picked_spot_is_the_next_click() {
    let mut h = harness("click");
    h.run_steps(3);
    click_plan(&mut h, (5.0, 4.0));
    assert_eq!(h.state().view.plan().selected, Some(4));
    h.get_by_label_contains("#4 at (5.00, 4.00) m, floor 0");

    h.get_by_role_and_label(Role::Button, "Pick on plan").click();
    h.run_steps(2);
    click_plan(&mut h, (3.0, 1.5));
    let (x, y) = h.state().view.tag_spot().expect("the click set the spot");
    assert!((x - 3.0).abs() < 0.05 && (y - 1.5).abs() < 0.05, "({x}, {y})");
}

/// A click on the plan at floor point `at_m`, through the plot's own transform.
fn click_plan(h: &mut Harness<'_, Alone>, at_m: (f64, f64)) {
    let transform = h.state().view.plan().transform.expect("the plan was drawn");
    let pos = transform.position_from_point(&egui_plot::PlotPoint::new(at_m.0, at_m.1));
    h.hover_at(pos);
    h.run_steps(1);
    h.drag_at(pos);
    h.run_steps(1);
    h.drop_at(pos);
    h.run_steps(2);
}
