//! Surveying driven as a user would, through `egui_kittest`, with the simulated beacon playing in real time:
//! tag spots picked on the plan or typed, accept, undo, calibrate, save and reopen; and a process killed
//! after accepting a fingerprint, whose journal the next start recovers.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use lumisurvey_core::frame::BeaconId;

use super::{LumiApp, SessionCommand, Settings, SourceKind, SurveyCommand, ViewId};

const LAMP_5: BeaconId = BeaconId::Manchester(0x0105);

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumisurvey-gui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn survey_settings() -> Settings {
    let mut settings =
        Settings { source: SourceKind::Simulated, view: ViewId::Survey, dwell_s: 1.0, ..Settings::default() };
    settings.sim.ids = "0x0105".into();
    settings
}

fn harness(settings: Settings, data_dir: &Path) -> Harness<'static, LumiApp> {
    Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_ui_state(
        |ui, app: &mut LumiApp| {
            app.logic(ui.ctx());
            app.show(ui);
        },
        LumiApp::with_data_dir(settings, data_dir.to_owned()),
    )
}

fn run_until(harness: &mut Harness<'_, LumiApp>, limit: Duration, done: impl Fn(&LumiApp) -> bool) {
    let start = Instant::now();
    while !done(harness.state()) {
        assert!(start.elapsed() < limit, "not done after {limit:?}; notice {:?}", harness.state().notice());
        harness.step();
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts the simulated beacon and waits for its first frames.
fn start_listening(harness: &mut Harness<'_, LumiApp>) {
    harness.state_mut().apply(SessionCommand::Start);
    run_until(harness, Duration::from_secs(20), |app| app.session().table().rows.contains_key(&LAMP_5));
}

/// A click on the plan at floor point `at_m`, through the plot's own transform.
fn click_plan(harness: &mut Harness<'_, LumiApp>, at_m: (f64, f64)) {
    let transform = harness.state().survey().plan().transform.expect("the plan was drawn");
    let pos = transform.position_from_point(&egui_plot::PlotPoint::new(at_m.0, at_m.1));
    harness.hover_at(pos);
    harness.run_steps(1);
    harness.drag_at(pos);
    harness.run_steps(1);
    harness.drop_at(pos);
    harness.run_steps(2);
}

/// Ctrl+Z.
fn undo(harness: &mut Harness<'_, LumiApp>) {
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run_steps(2);
}

/// Types the spot, tags it for the dwell and accepts the fingerprint.
fn tag_typed_spot(harness: &mut Harness<'_, LumiApp>, at_m: (f64, f64)) {
    harness.get_by_role_and_label(Role::SpinButton, "Spot x").set_value_accesskit(at_m.0);
    harness.run_steps(2);
    harness.get_by_role_and_label(Role::SpinButton, "Spot y").set_value_accesskit(at_m.1);
    harness.run_steps(2);
    tag_and_accept(harness);
}

fn tag_and_accept(harness: &mut Harness<'_, LumiApp>) {
    let before = harness.state().survey().doc().survey.fingerprints.len();
    harness.get_by_role_and_label(Role::Button, "Tag here").click();
    harness.run_steps(2);
    assert!(harness.state().survey().tagging().is_some(), "tagging started");
    run_until(harness, Duration::from_secs(20), |app| {
        app.survey().tagging().is_some_and(super::views::survey::tagging::Tagging::is_done)
    });
    harness.run_steps(2);
    harness.get_by_label_contains("Accept (1)").click();
    harness.run_steps(2);
    assert_eq!(harness.state().survey().doc().survey.fingerprints.len(), before + 1);
}

#[test]
fn two_tagged_spots_are_saved_and_reopen_with_their_beacons_and_strengths() {
    let dir = scratch("tag-save");
    let mut h = harness(survey_settings(), &dir);
    h.run_steps(3);
    start_listening(&mut h);
    let demo = h.state().survey().doc().survey.fingerprints.len();

    // The first spot picked on the plan, the beacon 2 m away.
    h.get_by_role_and_label(Role::Button, "Pick on plan").click();
    h.run_steps(2);
    click_plan(&mut h, (2.0, 3.0));
    let spot = h.state().survey().tag_spot().expect("the click set the spot");
    assert!((spot.0 - 2.0).abs() < 0.05 && (spot.1 - 3.0).abs() < 0.05, "{spot:?}");
    tag_and_accept(&mut h);

    // The second spot typed, the beacon moved to 4 m: 12 dB weaker (the light, and so the photocurrent,
    // falls as 1 / d^2).
    h.state_mut().settings_mut().sim.distance_m = 4.0;
    h.state_mut().apply(SessionCommand::UpdateSimulation);
    tag_typed_spot(&mut h, (6.5, 5.0));
    assert!(h.state().survey().doc().dirty);

    let path = dir.join("day 1.ron");
    h.state_mut().apply(SurveyCommand::SaveAs(path.clone()));
    h.run_steps(2);
    assert!(!h.state().survey().doc().dirty, "{:?}", h.state().notice);
    assert!(!dir.join("untitled.ron.journal").exists(), "a save removes the journal");
    drop(h);

    let reopened = harness(Settings { survey_path: Some(path.clone()), ..survey_settings() }, &dir);
    let app = reopened.state();
    assert!(!app.survey().offers_recovery());
    let fps = &app.survey().doc().survey.fingerprints;
    assert_eq!(fps.len(), demo + 2);
    let expected = [((2.0, 3.0), -26.0), ((6.5, 5.0), -38.0)];
    for (f, ((x, y), dbfs)) in fps[demo..].iter().zip(expected) {
        assert!((f.x_m - x).abs() < 0.05 && (f.y_m - y).abs() < 0.05, "{f:?}");
        assert_eq!(f.heard.len(), 1, "only lamp 5 plays: {f:?}");
        let heard = &f.heard[0];
        assert_eq!(heard.id, LAMP_5);
        // Within 1.5 dB of the simulated level; a 1 s dwell holds about 74 frames of 13.5 ms.
        assert!((heard.mean_dbfs - dbfs).abs() < 1.5, "{heard:?}");
        assert!(heard.frames_ok >= 50 && heard.frames_bad == 0, "{heard:?}");
        assert_eq!(f.receiver, "simulated");
        assert!((f.dwell_s - 1.0).abs() < 1e-9 && (f.z_m - 0.8).abs() < 1e-9);
    }
    assert!(app.survey().doc().survey.receivers.iter().any(|r| r.name == "simulated"));
    // The embedded demo's plan went beside the saved survey, and opens from there.
    assert_eq!(app.survey().doc().survey.floors[0].plan.as_deref(), Some("demo_floor.png"));
    assert!(dir.join("demo_floor.png").exists());
    assert!(app.survey().doc().plan_bytes("demo_floor.png").is_ok());
}

#[test]
fn undo_removes_the_last_fingerprint_and_redo_brings_it_back() {
    let dir = scratch("undo");
    let mut h = harness(survey_settings(), &dir);
    h.run_steps(3);
    start_listening(&mut h);
    let demo = h.state().survey().doc().survey.fingerprints.len();
    tag_typed_spot(&mut h, (3.0, 3.0));
    tag_typed_spot(&mut h, (4.0, 3.0));
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo + 2);
    // From the keyboard: T tags the spot, Esc discards, T again and Enter accepts.
    h.key_press(egui::Key::T);
    h.run_steps(2);
    assert!(h.state().survey().tagging().is_some());
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert!(h.state().survey().tagging().is_none());
    h.key_press(egui::Key::T);
    run_until(&mut h, Duration::from_secs(20), |app| {
        app.survey().tagging().is_some_and(super::views::survey::tagging::Tagging::is_done)
    });
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo + 3);
    undo(&mut h);

    undo(&mut h);
    let fps = &h.state().survey().doc().survey.fingerprints;
    assert_eq!(fps.len(), demo + 1);
    assert!((fps[demo].x_m - 3.0).abs() < 1e-9, "the last one went");

    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo + 2);

    // Select the new fingerprint by clicking it, delete it with the Delete key, undo brings it back.
    click_plan(&mut h, (4.0, 3.0));
    assert_eq!(h.state().survey().plan().selected, Some(demo + 1));
    h.key_press(egui::Key::Delete);
    h.run_steps(2);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo + 1);
    undo(&mut h);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo + 2);
}

#[test]
fn calibrating_the_scale_gives_the_typed_distance_back() {
    let dir = scratch("calibrate");
    let mut h = harness(Settings { view: ViewId::Survey, ..Settings::default() }, &dir);
    h.run_steps(3);
    h.get_by_role_and_label(Role::Button, "Calibrate scale").click();
    h.run_steps(2);
    let (a, b): ((f64, f64), (f64, f64)) = ((1.0, 1.0), (7.0, 5.0));
    click_plan(&mut h, a);
    click_plan(&mut h, b);
    let c = h.state().survey().plan().calibration.clone();
    let (a_px, b_px) = (c.a_px.expect("A picked"), c.b_px.expect("B picked"));
    h.get_by_role_and_label(Role::SpinButton, "A to B is").set_value_accesskit(12.5);
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Apply").click();
    h.run_steps(2);

    let floor = &h.state().survey().doc().survey.floors[0];
    let t = floor.plan_from_floor;
    let (pa, pb) = (t.floor_from_plan(a_px.0, a_px.1), t.floor_from_plan(b_px.0, b_px.1));
    let measured = (pb.0 - pa.0).hypot(pb.1 - pa.1);
    assert!((measured - 12.5).abs() < 1e-6, "A to B now measures {measured} m");
    // Under the old scale (50 px/m) the clicks were 7.2 m apart: the scale grew by 12.5 / 7.2.
    let old: f64 = (b.0 - a.0).hypot(b.1 - a.1);
    assert!((t.scale_px_per_m - 50.0 * old / 12.5).abs() < 0.5, "scale {}", t.scale_px_per_m);
    undo(&mut h);
    assert_eq!(h.state().survey().doc().survey.floors[0].plan_from_floor.scale_px_per_m, 50.0);
}

/// Set by the kill test for the child process it starts (this test binary again, running only
/// [`child_accepts_a_fingerprint_and_waits_to_be_killed`]).
const CHILD_DIR_VAR: &str = "LUMISURVEY_TEST_CHILD_DIR";

#[test]
#[ignore = "the kill test's child process: run by a_killed_app_recovers_its_accepted_fingerprint"]
fn child_accepts_a_fingerprint_and_waits_to_be_killed() {
    let Some(dir) = std::env::var_os(CHILD_DIR_VAR).map(PathBuf::from) else { return };
    let mut h = harness(survey_settings(), &dir);
    h.run_steps(3);
    start_listening(&mut h);
    tag_typed_spot(&mut h, (2.5, 4.5));
    std::fs::write(dir.join("accepted"), "").unwrap();
    loop {
        h.step();
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_killed_app_recovers_its_accepted_fingerprint() {
    let dir = scratch("kill");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "gui::survey_tests::child_accepts_a_fingerprint_and_waits_to_be_killed", "--ignored"])
        .env(CHILD_DIR_VAR, &dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !dir.join("accepted").exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the child ended before accepting: {status}");
        }
        assert!(start.elapsed() < Duration::from_secs(90), "the child did not accept a fingerprint");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL: no chance to save
    child.wait().unwrap();

    let mut h = harness(survey_settings(), &dir);
    h.run_steps(3);
    assert!(h.state().survey().offers_recovery(), "the next start offers the journal");
    let demo = h.state().survey().doc().survey.fingerprints.len();
    // Ctrl+Z while the offer waits changes nothing (and does not touch the journal).
    undo(&mut h);
    assert!(h.state().survey().offers_recovery());
    h.get_by_role_and_label(Role::Button, "Recover").click();
    h.run_steps(2);
    let app = h.state();
    assert!(!app.survey().offers_recovery());
    assert_eq!(app.survey().doc().survey.fingerprints.len(), demo + 1);
    let f = app.survey().doc().survey.fingerprints.last().unwrap();
    assert!((f.x_m - 2.5).abs() < 1e-9 && (f.y_m - 4.5).abs() < 1e-9);
    assert_eq!(f.heard[0].id, LAMP_5);
    assert!(f.heard[0].frames_ok >= 50, "{f:?}");
    assert!(app.survey().doc().dirty, "recovered work is unsaved until saved");
    // Undo reaches back across the crash.
    undo(&mut h);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo);
}

#[test]
fn a_walk_spreads_its_fingerprints_between_start_and_end() {
    let dir = scratch("walk");
    let mut h = harness(survey_settings(), &dir);
    h.run_steps(3);
    start_listening(&mut h);
    let demo = h.state().survey().doc().survey.fingerprints.len();
    h.get_by_role_and_label(Role::SpinButton, "Spot x").set_value_accesskit(1.0);
    h.get_by_role_and_label(Role::SpinButton, "Spot y").set_value_accesskit(1.0);
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Start walk here").click();
    h.run_steps(2);
    let start_s = h.state().survey().tagging().expect("walking").start_s;
    // Walk 4 m in 2 s of samples, then end at the typed spot.
    run_until(&mut h, Duration::from_secs(20), |app| app.session().now_s() > start_s + 2.0);
    h.get_by_role_and_label(Role::SpinButton, "Spot x").set_value_accesskit(5.0);
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "End walk at the spot").click();
    h.run_steps(2);
    // A fingerprint every 0.5 m: 8 of them, at 1.25, 1.75, ... 4.75 m.
    h.get_by_label_contains("Accept (8)").click();
    h.run_steps(2);
    let fps = &h.state().survey().doc().survey.fingerprints[demo..];
    assert_eq!(fps.len(), 8);
    for (i, f) in fps.iter().enumerate() {
        let x = 1.25 + 0.5 * i as f64;
        assert!((f.x_m - x).abs() < 1e-9 && (f.y_m - 1.0).abs() < 1e-9, "{f:?}");
        assert_eq!(f.heard[0].id, LAMP_5);
        // About 0.25 s each: 18 frames of 13.5 ms, give or take the walk's ends.
        assert!(f.heard[0].frames_ok >= 10, "{f:?}");
    }
    // One undo takes the whole walk back.
    undo(&mut h);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), demo);
}

#[test]
fn unsaved_changes_are_asked_about_before_a_new_survey() {
    let dir = scratch("unsaved");
    let mut h = harness(Settings { view: ViewId::Survey, ..Settings::default() }, &dir);
    h.run_steps(3);
    h.state_mut().apply(SurveyCommand::DeleteSelected); // nothing selected: no change
    h.state_mut().survey_mut().select(Some(0));
    h.state_mut().apply(SurveyCommand::DeleteSelected);
    h.run_steps(2);
    assert!(h.state().survey().doc().dirty);
    let left = h.state().survey().doc().survey.fingerprints.len();

    h.get_by_role_and_label(Role::Button, "New").click();
    // A new window is laid out unseen on its first frame.
    h.run_steps(4);
    assert_eq!(h.state().survey().unsaved_prompt(), Some(&super::views::survey::Then::New));
    h.get_by_role_and_label(Role::Button, "Don't save");
    h.get_by_role_and_label(Role::Button, "Cancel").click();
    h.run_steps(2);
    assert_eq!(h.state().survey().doc().survey.fingerprints.len(), left, "Cancel keeps the survey");

    h.get_by_role_and_label(Role::Button, "New").click();
    h.run_steps(4);
    h.get_by_role_and_label(Role::Button, "Don't save").click();
    h.run_steps(2);
    let app = h.state();
    assert!(app.survey().doc().survey.fingerprints.is_empty() && !app.survey().doc().dirty);
    assert!(!dir.join("untitled.ron.journal").exists(), "the discarded work's journal is gone");
}

#[test]
fn a_floor_is_added_from_a_plan_and_a_broken_image_is_a_message() {
    let dir = scratch("floor");
    let png = dir.join("level 2.png");
    let image = image::RgbaImage::from_pixel(400, 300, image::Rgba([200, 220, 240, 255]));
    image.save(&png).unwrap();
    let broken = dir.join("broken.png");
    std::fs::write(&broken, b"\x89PNG\r\n\x1a\n not really").unwrap();

    let mut h = harness(Settings { view: ViewId::Survey, ..Settings::default() }, &dir);
    h.run_steps(3);
    h.state_mut().apply(SurveyCommand::AddFloor(broken));
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.survey().doc().survey.floors.len(), 1);
    let notice = app.notice().expect("a message");
    assert!(notice.is_error && notice.text.contains("PNG"), "{notice:?}");

    h.state_mut().apply(SurveyCommand::AddFloor(png));
    h.run_steps(3);
    let app = h.state();
    assert_eq!(app.survey().doc().survey.floors.len(), 2);
    let floor = &app.survey().doc().survey.floors[1];
    assert_eq!((floor.name.as_str(), floor.plan_size_px), ("level 2", Some((400, 300))));
    assert_eq!(app.survey().plan().floor, floor.id, "the new floor is shown");
    assert!(app.survey().plan().plan_error(floor).is_none());
}

#[test]
fn closing_the_window_with_unsaved_changes_asks_first() {
    let dir = scratch("quit");
    let mut h = harness(Settings { view: ViewId::Survey, ..Settings::default() }, &dir);
    h.run_steps(3);
    h.state_mut().survey_mut().select(Some(0));
    h.state_mut().apply(SurveyCommand::DeleteSelected);
    h.input_mut().viewports.entry(egui::ViewportId::ROOT).or_default().events.push(egui::ViewportEvent::Close);
    h.run_steps(4);
    assert_eq!(h.state().survey().unsaved_prompt(), Some(&super::views::survey::Then::Quit));
    h.get_by_role_and_label(Role::Button, "Cancel").click();
    h.run_steps(2);
    let app = h.state();
    assert!(app.survey().unsaved_prompt().is_none() && app.survey().doc().dirty, "Cancel stays, the work kept");
    assert!(dir.join("untitled.ron.journal").exists(), "and journaled");
}

#[test]
fn a_heard_beacon_the_survey_lacks_is_offered_and_placed_by_a_click() {
    let dir = scratch("beacons");
    let mut settings = survey_settings();
    settings.sim.ids = "0x2a5c".into();
    let mut h = harness(settings, &dir);
    h.run_steps(3);
    h.state_mut().apply(SessionCommand::Start);
    let new: BeaconId = "0x2a5c".parse().unwrap();
    run_until(&mut h, Duration::from_secs(20), |app| app.session().table().rows.contains_key(&new));
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Add 0x2a5c").click();
    h.run_steps(2);
    let beacons = &h.state().survey().doc().survey.beacons;
    let index = beacons.iter().position(|b| b.id == new).expect("added");
    // At the rate the decoder measured, a few seconds in: within 0.1 % of the simulated 4000 chips/s.
    let rate = beacons[index].rate_hz.expect("the rate it was heard at");
    assert!((rate - 4000.0).abs() < 4.0, "at the rate it was heard: {rate}");
    assert!(beacons[index].position_m.is_none());

    // Its Place button, then a click on the plan.
    h.get_all_by_role_and_label(Role::Button, "Place").nth(index).expect("a Place button a beacon").click();
    h.run_steps(2);
    click_plan(&mut h, (3.0, 4.0));
    let (x, y, _) = h.state().survey().doc().survey.beacons[index].position_m.expect("placed");
    assert!((x - 3.0).abs() < 0.05 && (y - 4.0).abs() < 0.05, "({x}, {y})");
    undo(&mut h);
    assert!(h.state().survey().doc().survey.beacons[index].position_m.is_none());
    undo(&mut h);
    assert!(h.state().survey().doc().survey.beacon(new).is_none());
}

#[test]
fn setting_the_origin_makes_the_clicked_point_zero() {
    let dir = scratch("origin");
    let mut h = harness(Settings { view: ViewId::Survey, ..Settings::default() }, &dir);
    h.run_steps(3);
    let before = h.state().survey().doc().survey.floors[0].plan_from_floor;
    h.get_by_role_and_label(Role::Button, "Set origin").click();
    h.run_steps(2);
    click_plan(&mut h, (2.0, 1.5));
    let after = h.state().survey().doc().survey.floors[0].plan_from_floor;
    // The pixel that was (2, 1.5) m is now (0, 0); the scale is unchanged.
    let px = before.plan_from_floor(2.0, 1.5);
    let (x, y) = after.floor_from_plan(px.0, px.1);
    assert!(x.abs() < 0.05 && y.abs() < 0.05, "({x}, {y})");
    assert_eq!(after.scale_px_per_m, before.scale_px_per_m);
}

/// A file dropped on the window, as eframe hands it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn drop_files(h: &mut Harness<'_, LumiApp>, paths: &[&Path]) {
    for path in paths {
        let file: egui::DroppedFileHandle = std::sync::Arc::new(Dropped(path.to_path_buf()));
        h.input_mut().dropped_files.push(file);
    }
    h.run_steps(3);
}

#[test]
fn files_dropped_on_the_window_open_a_survey_its_plan_and_a_wav_source() {
    use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
    use lumisurvey_core::survey::{Floor, PlanTransform, Survey};

    let dir = scratch("dropped");
    let survey_path = dir.join("office.ron");
    let mut survey = Survey::new("office");
    let floor = Floor {
        id: "0".into(),
        name: "ground".into(),
        height_m: 0.0,
        plan: None,
        plan_from_floor: PlanTransform::default(),
        plan_size_px: None,
    };
    survey.floors.push(floor);
    lumisurvey_core::survey::save(&survey_path, &survey).unwrap();
    let (png, second) = (dir.join("ground.png"), dir.join("upstairs.png"));
    image::RgbaImage::from_pixel(320, 200, image::Rgba([200, 220, 240, 255])).save(&png).unwrap();
    std::fs::copy(&png, &second).unwrap();
    let wav = dir.join("take.wav");
    write_wav(&wav, &vec![0.0; 4800], 48_000, SampleFormat::Int(16)).unwrap();

    let mut h = harness(Settings { source: SourceKind::Simulated, ..Settings::default() }, &dir);
    h.run_steps(3);
    drop_files(&mut h, &[&wav, &png, &survey_path]);
    let app = h.state();
    assert_eq!(app.settings().view, ViewId::Survey);
    assert_eq!(app.survey().doc().path.as_deref(), Some(survey_path.as_path()));
    let floor = &app.survey().doc().survey.floors[0];
    assert_eq!((floor.plan.as_deref(), floor.plan_size_px), (Some("ground.png"), Some((320, 200))));
    assert_eq!(app.settings().source, SourceKind::Wav);
    assert_eq!(app.session().wav().map(|w| w.path.clone()), Some(wav.clone()));

    // The floor has its plan now: another image is a new floor, said so.
    drop_files(&mut h, &[&second]);
    let app = h.state();
    assert_eq!(app.survey().doc().survey.floors.len(), 2);
    assert!(app.notice().is_some_and(|n| n.text.contains("new floor")), "{:?}", app.notice());
    drop_files(&mut h, &[&dir.join("notes.txt")]);
    assert!(h.state().notice().is_some_and(|n| n.is_error && n.text.ends_with("notes.txt")));
}
