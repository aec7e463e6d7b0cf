//! The survey view alone, over a small survey made here (one floor, two lamps, nine fingerprints) and a
//! canned session with no capture; jobs run as they start; tags are made from detections written here.
//! Nothing waits on a clock.

use std::path::PathBuf;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use lumisurvey_core::audio::Detection;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::{Fingerprint, Floor, Heard, PlanTransform, Survey, SurveyBeacon};

use super::document::Document;
use super::plan::CALIBRATE_PROMPT;
use super::tagging::{Kind, Tagging};
use super::{SurveyAction, SurveyCommand, SurveyView};
use crate::gui::actions::{Action, ActionStates};
use crate::gui::context::Outbox;
use crate::gui::session::Session;
use crate::gui::session::data::{BeaconTable, Window};
use crate::gui::settings::Settings;
use crate::gui::views::{View, alone};

const LAMP_A: BeaconId = BeaconId::Manchester(0x0001);
const LAMP_B: BeaconId = BeaconId::Manchester(0x0002);
/// Heard by the session but not in the survey.
const STRANGER: BeaconId = BeaconId::Manchester(0x00ff);

type Alone = alone::Alone<SurveyView>;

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

fn harness(name: &str) -> Harness<'static, Alone> {
    let dir = data_dir(name);
    let mut settings = Settings::default();
    let mut view = SurveyView::open(&settings, dir.clone(), &mut Outbox::default());
    view.replace_document(Document::new(small_survey(), None, dir), &mut settings);
    let mut table = BeaconTable::default();
    let heard = Detection {
        id: STRANGER,
        t_s: 0.5,
        amplitude: 0.05,
        crc_ok: true,
        confidence: 1.0,
        chip_rate_hz: 4000.0,
        under: 0,
    };
    table.add(&heard);
    let session = Session::canned(Window::default(), table);
    Alone::new(view, session, settings).harness_from(Harness::builder())
}

#[test]
fn the_panel_shows_the_survey_its_beacons_and_the_heatmap_of_the_first() {
    let mut h = harness("panel");
    h.run_steps(3);
    h.get_by_label("small (no file)");
    h.get_by_label("9 fingerprints, 2 beacons, 1 floor");
    h.get_by_label("0x0001");
    h.get_by_label("(2.00, 4.00, 3.00) m");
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

    h.state_mut().apply(SurveyCommand::Undo);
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

/// Six lamps and how strongly each is heard a metre from (5, 4).
const SIX: [(u16, f64); 6] = [(1, -20.0), (2, -25.0), (3, -30.0), (4, -32.0), (5, -35.0), (6, -38.0)];

/// The small survey with its fingerprints replaced by five a metre round (5, 4), each hearing the six lamps.
fn six_lamps_round_the_middle(h: &mut Harness<'_, Alone>) {
    let mut survey = small_survey();
    survey.fingerprints = [(4.0, 4.0), (6.0, 4.0), (5.0, 3.0), (5.0, 5.0), (6.0, 5.0)]
        .map(|(x, y)| {
            let heard = SIX
                .iter()
                .map(|&(id, mean_dbfs)| Heard {
                    id: BeaconId::Manchester(id),
                    mean_dbfs,
                    std_db: 0.5,
                    frames_ok: 20,
                    frames_bad: 0,
                })
                .collect();
            Fingerprint::new((x, y, 0.8), "0", heard)
        })
        .to_vec();
    let a = h.state_mut();
    let dir = a.view.data_dir.clone();
    a.view.replace_document(Document::new(survey, None, dir), &mut a.settings);
}

/// Twelve good frames a beacon, a tenth of a second apart, from each `(id, dBFS)` of `heard`.
fn frames(heard: &[(u16, f64)]) -> Vec<Detection> {
    let mut found = Vec::new();
    for i in 0..12 {
        for &(id, dbfs) in heard {
            let amplitude = 10f64.powf(dbfs / 20.0);
            let t_s = 0.05 + 0.1 * f64::from(i);
            found.push(Detection {
                id: BeaconId::Manchester(id),
                t_s,
                amplitude,
                crc_ok: true,
                confidence: 1.0,
                chip_rate_hz: 4000.0,
                under: 0,
            });
        }
    }
    found
}

/// A two-second dwell at `at_m` that heard `heard`, finished.
fn dwell(at_m: (f64, f64), heard: &[(u16, f64)]) -> Tagging {
    let mut tag = Tagging::new(Kind::Dwell { at_m, dwell_s: 2.0 }, "0", 0.0);
    tag.add(&frames(heard));
    tag.advance(2.0);
    tag
}

#[test]
fn a_tag_hearing_one_lamp_where_its_neighbours_hear_six_is_flagged_and_can_still_be_accepted() {
    let mut h = harness("doubt");
    six_lamps_round_the_middle(&mut h);
    h.state_mut().view.tagging = Some(dwell((5.0, 4.0), &SIX[..1]));
    h.run_steps(3);
    h.get_by_label("This tag at (5.00, 4.00) m hears 1 beacon; its 5 neighbours within 3 m hear 6 on average.");
    // Drawn on the plan before Accept, as a point waiting that is doubted.
    let marks = &h.state().view.plan().marks_drawn;
    let doubted: Vec<_> = marks.iter().filter(|m| m.name == "doubted").collect();
    assert_eq!(doubted.len(), 1);
    assert_eq!(doubted[0].at_m, (5.0, 4.0));
    assert!(marks.iter().all(|m| m.name != "pending"));

    h.get_by_role_and_label(Role::Button, "Accept (1)").click();
    h.run_steps(2);
    assert_eq!(h.state().view.doc().survey.fingerprints.len(), 6, "flagged, and accepted all the same");
    assert_eq!(h.state().last_said(), "Accepted 1 fingerprint at (5.00, 4.00) m on floor 0; 6 in the survey");
    assert!(h.state().view.plan().marks_drawn.iter().all(|m| m.name != "doubted"), "no longer waiting");
}

#[test]
fn a_tag_that_agrees_with_its_neighbours_is_not_flagged() {
    let mut h = harness("agree");
    six_lamps_round_the_middle(&mut h);
    h.state_mut().view.tagging = Some(dwell((5.0, 4.0), &SIX));
    h.run_steps(3);
    assert!(h.query_by_label_contains("neighbours").is_none(), "nothing doubted");
    assert_eq!(h.state().view.pending().map(|p| p.doubted().count()), Some(0));
    let marks = &h.state().view.plan().marks_drawn;
    assert_eq!(marks.iter().filter(|m| m.name == "pending").count(), 1);
    assert!(marks.iter().all(|m| m.name != "doubted"));
    h.get_by_role_and_label(Role::Button, "Accept (1)");
}

#[test]
fn a_walks_points_are_drawn_on_the_plan_before_it_is_accepted() {
    let mut h = harness("walk");
    let mut walk = Tagging::new(Kind::Walk { start_m: (1.0, 1.0), end_m: None, step_m: 1.0 }, "0", 0.0);
    // Lamp A heard ten times a second for the four seconds of a 4 m walk.
    let found: Vec<Detection> = (0..40)
        .map(|i| Detection {
            id: LAMP_A,
            t_s: 0.05 + 0.1 * f64::from(i),
            amplitude: 0.05,
            crc_ok: true,
            confidence: 1.0,
            chip_rate_hz: 4000.0,
            under: 0,
        })
        .collect();
    walk.add(&found);
    walk.end_walk((5.0, 1.0), 4.0);
    h.state_mut().view.tagging = Some(walk);
    h.run_steps(3);
    let pending: Vec<(f64, f64)> =
        h.state().view.plan().marks_drawn.iter().filter(|m| m.name == "pending").map(|m| m.at_m).collect();
    assert_eq!(pending.len(), 4, "{pending:?}");
    assert!(pending.iter().all(|&(x, y)| (1.0..=5.0).contains(&x) && (y - 1.0).abs() < 1e-9), "{pending:?}");
    h.get_by_role_and_label(Role::Button, "Accept (4)").click();
    h.run_steps(2);
    assert!(h.state().last_said().starts_with("Accepted 4 fingerprints from (1.50, 1.00) m to (4.50, 1.00) m"));
}

#[test]
fn deleting_and_moving_a_fingerprint_say_so_in_the_status_bar() {
    let mut h = harness("delete-move");
    h.run_steps(3);
    h.state_mut().view.select(Some(4));
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Delete").click();
    h.run_steps(2);
    assert_eq!(h.state().last_said(), "Deleted fingerprint #4 at (5.00, 4.00) m on floor 0; 8 in the survey");
    assert_eq!(h.state().view.doc().survey.fingerprints.len(), 8);

    h.state_mut().view.select(Some(0));
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Move on plan").click();
    h.run_steps(2);
    click_plan(&mut h, (3.0, 1.5));
    let said = h.state().last_said().to_owned();
    assert!(said.starts_with("Moved fingerprint #0 from (2.00, 2.00) m to ("), "{said}");
    let f = &h.state().view.doc().survey.fingerprints[0];
    assert!((f.x_m - 3.0).abs() < 0.05 && (f.y_m - 1.5).abs() < 0.05, "({}, {})", f.x_m, f.y_m);
}

#[test]
fn the_calibration_distance_starts_at_what_the_current_scale_makes_it() {
    let mut h = harness("calibrate");
    h.run_steps(3);
    h.get_by_role_and_label(Role::Button, "Calibrate scale").click();
    h.run_steps(2);
    // 5 m apart at the floor's 50 px/m.
    click_plan(&mut h, (1.0, 1.0));
    click_plan(&mut h, (4.0, 5.0));
    let distance_m = h.state().view.plan().calibration.distance_m;
    assert!((distance_m - 5.0).abs() < 0.05, "{distance_m}");
    let field = h.get_by_role_and_label(Role::SpinButton, "A to B is");
    let shown = field.accesskit_node().numeric_value().expect("a number");
    assert!((shown - distance_m).abs() < 1e-9, "the field shows {shown}");
    h.get_by_role_and_label(Role::Button, "Apply");
}

#[test]
fn a_floor_added_from_a_plan_asks_for_its_scale_in_the_panel_and_on_the_plan() {
    let mut h = harness("new-floor");
    h.run_steps(2);
    let png = data_dir("new-floor-plan").join("upstairs.png");
    image::RgbImage::new(200, 100).save(&png).unwrap();
    h.state_mut().apply(SurveyCommand::AddFloor(png));
    h.run_steps(3);
    assert_eq!(h.get_all_by_label(CALIBRATE_PROMPT).count(), 2, "in the panel and over the plan");
    h.get_by_label_contains("px/m (a guess)");
}

#[test]
fn the_heatmap_has_a_colour_bar_and_the_survey_a_progress_line() {
    let mut h = harness("bar");
    h.run_steps(3);
    h.get_by_label("-20 dBFS");
    h.get_by_label("-40 dBFS");
    h.get_by_label_contains("9 points tagged · ");
    h.get_by_label_contains("% of floor 0 covered at 1 m spacing");
}

#[test]
fn a_dot_shows_its_readings_on_hover() {
    let mut h = harness("hover");
    h.ctx.all_styles_mut(|s| s.interaction.tooltip_delay = 0.0);
    h.run_steps(3);
    let transform = h.state().view.plan().transform.expect("the plan was drawn");
    h.hover_at(transform.position_from_point(&egui_plot::PlotPoint::new(5.0, 4.0)));
    h.run_steps(3);
    h.get_by_label("(5.00, 4.00) m on floor 0");
    h.get_by_label("0x0001 (lamp A): -30.0 dBFS");
}
