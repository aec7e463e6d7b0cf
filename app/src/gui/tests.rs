//! The window driven as a user would, through `egui_kittest`: widgets found by role and label, clicked and
//! typed into, with the real capture (the simulated beacon in real time) behind them.

use std::time::{Duration, Instant};

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};

use super::{LumiApp, SessionCommand, Settings, SourceKind};

fn harness(settings: Settings) -> Harness<'static, LumiApp> {
    Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_ui_state(
        |ui, app: &mut LumiApp| {
            app.logic(ui.ctx());
            app.show(ui);
        },
        // A data folder of its own: no journal of the user's is offered for recovery here.
        LumiApp::with_data_dir(
            settings,
            std::env::temp_dir().join(format!("lumisurvey-gui-tests-{}", std::process::id())),
        ),
    )
}

/// Steps the harness in real time until `done` holds, for at most `limit` (the simulated beacon plays at
/// real speed, so its first frames take a moment).
fn run_until(harness: &mut Harness<'_, LumiApp>, limit: Duration, done: impl Fn(&Harness<'_, LumiApp>) -> bool) {
    let start = Instant::now();
    while !done(harness) {
        assert!(start.elapsed() < limit, "not done after {limit:?}; status {:?}", harness.state().session().status());
        harness.step();
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The frozen window's frames are found (the analysis job is done).
fn analysed(h: &Harness<'_, LumiApp>) -> bool {
    h.state().live().frozen().is_some_and(|f| f.analysis.is_some())
}

#[test]
fn choosing_the_simulated_source_shows_its_id_in_the_table() {
    let mut settings = Settings { source: SourceKind::Wav, ..Settings::default() };
    settings.sim.ids = "0x2a5c".into();
    let mut harness = harness(settings);
    harness.run_steps(2);
    assert!(harness.query_by_label("0x2a5c").is_none());
    harness.get_by_role_and_label(Role::RadioButton, "Simulated beacon").click();
    run_until(&mut harness, Duration::from_secs(20), |h| h.query_by_label("0x2a5c").is_some());
    let app = harness.state();
    assert_eq!(app.settings().source, SourceKind::Simulated);
    harness.get_by_label("SIMULATED beacon");
    let app = harness.state();
    let row = app.session().table().rows.values().next().unwrap();
    assert!(!app.survey().labels().contains_key(&"0x2a5c".parse().unwrap()));
    assert!(row.frames_ok >= 2, "{row:?}");
    // -26 dBFS at the default 2 m (SWING_AT_1M_DBFS - 12 dB), within 1.5 dB.
    assert!((row.amplitude_dbfs() + 26.0).abs() < 1.5, "{row:?}");
    assert_eq!(app.session().dropped_samples(), 0);
}

#[test]
fn the_default_simulated_beacon_is_a_lamp_of_the_demo_survey_and_shows_its_label() {
    let mut harness = harness(Settings { source: SourceKind::Simulated, ..Settings::default() });
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(20), |h| h.query_by_label("0x0105").is_some());
    harness.get_by_label("lamp 5");
}

#[test]
fn freezing_and_moving_a_cursor_reads_the_time_between_cursors() {
    let settings = Settings { source: SourceKind::Simulated, window_s: 0.1, ..Settings::default() };
    let mut harness = harness(settings);
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(20), |h| {
        h.state().session().table().rows.values().any(|r| r.frames_ok >= 45)
    });
    harness.get_by_role_and_label(Role::Button, "Freeze").click();
    run_until(&mut harness, Duration::from_secs(20), analysed);
    let frozen = harness.state().live().frozen().expect("frozen");
    let start = frozen.window.start_s();
    assert!(frozen.window.samples.len() >= 24_000, "a freeze holds at least 0.5 s");
    assert!(frozen.frames().len() >= 30, "0.5 s holds 37 frames of 13.5 ms: {}", frozen.frames().len());
    assert!(frozen.frames().iter().all(|f| f.crc_ok));

    // Cursor A 12.5 ms after the window's start, cursor B 37.5 ms after: 25 ms, 40 Hz, 1200 samples.
    harness.get_by_role_and_label(Role::SpinButton, "Cursor A").set_value_accesskit(start + 0.0125);
    harness.run_steps(2);
    harness.get_by_role_and_label(Role::SpinButton, "Cursor B").set_value_accesskit(start + 0.0375);
    harness.run_steps(2);
    let reading = harness.get_by_label_contains("Δt =");
    let text = reading.accesskit_node().value().unwrap_or_default();
    assert!(text.contains("Δt = 25.0 ms"), "{text}");
    assert!(text.contains("1/Δt = 40.00 Hz"), "{text}");
    assert!(text.contains("1200 samples"), "{text}");

    // Resume goes back to the live view.
    harness.get_by_role_and_label(Role::Button, "Resume").click();
    harness.run_steps(2);
    assert!(harness.state().live().frozen().is_none());
}

#[test]
fn guessing_the_chip_rate_of_a_frozen_window_finds_the_beacons_clock() {
    let mut settings = Settings { source: SourceKind::Simulated, window_s: 1.0, ..Settings::default() };
    settings.sim.clock_ppm = 12_000.0;
    let mut harness = harness(settings);
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(20), |h| h.state().session().window().samples.len() >= 48_000);
    harness.get_by_role_and_label(Role::Button, "Freeze").click();
    harness.run_steps(2);
    harness.get_by_role_and_label(Role::Button, "Guess chip rate").click();
    let guessed =
        |h: &Harness<'_, LumiApp>| h.state().live().frozen().is_some_and(|f| f.guessed_chip_rates_hz.is_some());
    run_until(&mut harness, Duration::from_secs(20), guessed);
    let rates = harness.state().live().frozen().and_then(|f| f.guessed_chip_rates_hz.clone()).unwrap();
    assert_eq!(rates.len(), 1, "one beacon, one rate: {rates:?}");
    let guess = rates[0];
    // 4000 chips/s + 1.2 %, within 0.2 %.
    assert!((guess - 4048.0).abs() < 8.0, "{guess}");
}

#[test]
fn a_missing_wav_file_is_a_message_not_a_crash() {
    let mut harness = harness(Settings { source: SourceKind::Wav, ..Settings::default() });
    harness.state_mut().apply(SessionCommand::LoadWav("/nonexistent/capture.wav".into()));
    harness.run_steps(2);
    let app = harness.state();
    assert!(!app.session().is_capturing());
    let notice = app.notice().unwrap();
    assert!(notice.is_error && notice.text.contains("/nonexistent/capture.wav"), "{notice:?}");
}

#[test]
fn file_names_carry_the_utc_time() {
    let t = std::time::UNIX_EPOCH + Duration::from_secs(1_765_730_000); // 2025-12-14 16:33:20 UTC
    assert_eq!(super::session::utc_stamp(t), "20251214-163320");
    assert_eq!(super::session::utc_stamp(std::time::UNIX_EPOCH + Duration::from_secs(951_782_400)), "20000229-000000");
}

#[test]
fn a_recording_and_the_exports_are_files_that_read_back() {
    use lumisurvey_core::audio::wav::read_wav;
    use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};

    let dir = std::env::temp_dir().join(format!("lumisurvey-gui-exports-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut settings =
        Settings { source: SourceKind::Simulated, export_dir: Some(dir.clone()), window_s: 0.1, ..Settings::default() };
    settings.sim.ids = "0x1234".into();
    let mut harness = harness(settings);
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(20), |h| !h.state().session().window().samples.is_empty());
    harness.get_by_role_and_label(Role::Button, "Record").click();
    harness.run_steps(2);
    let from = harness.state().session().now_s();
    run_until(&mut harness, Duration::from_secs(20), |h| h.state().session().now_s() > from + 1.0);
    harness.get_by_role_and_label(Role::Button, "Stop recording").click();
    harness.run_steps(2);
    let files = |suffix: &str| -> Vec<std::path::PathBuf> {
        let mut found: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.display().to_string().ends_with(suffix))
            .collect();
        found.sort();
        found
    };
    let recordings = files(".wav");
    assert_eq!(recordings.len(), 1, "{recordings:?}");
    assert!(files(".partial").is_empty());
    let audio = read_wav(&recordings[0], 0).unwrap();
    assert!(audio.samples.len() >= 48_000, "{} samples recorded", audio.samples.len());
    let config = DecoderConfig::new(48_000.0).check().unwrap();
    let report = RobustDecoder::new(&config).decode(&audio.samples);
    assert_eq!(report.beacons.len(), 1);
    assert_eq!(report.beacons[0].id.to_string(), "0x1234");
    assert!(report.beacons[0].frames_ok >= 60, "{:?}", report.beacons[0]);

    run_until(&mut harness, Duration::from_secs(20), |h| h.state().session().now_s() > from + 1.6);
    harness.get_by_role_and_label(Role::Button, "Freeze").click();
    run_until(&mut harness, Duration::from_secs(20), analysed);
    harness.get_by_role_and_label(Role::Button, "Export WAV").click();
    harness.run_steps(1);
    harness.get_by_role_and_label(Role::Button, "Export bits").click();
    harness.run_steps(1);
    let window = files(".wav").into_iter().find(|p| p.display().to_string().contains("-window-"));
    let window = read_wav(&window.unwrap(), 0).unwrap();
    assert_eq!(window.samples.len(), 24_000, "a freeze holds 0.5 s");
    let bits_file = files(".txt");
    let bits = std::fs::read_to_string(&bits_file[0]).unwrap();
    let frames: Vec<&str> = bits.lines().skip(1).collect();
    assert!(frames.len() >= 30, "{bits}");
    assert!(frames.iter().all(|l| l.ends_with("0x1234\tok\t00010010 00110100 11110001")), "{bits}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_device_shows_why_and_offers_a_restart() {
    let settings =
        Settings { source: SourceKind::Device, device: Some("no such sound card".into()), ..Settings::default() };
    let mut harness = harness(settings);
    harness.state_mut().apply(SessionCommand::Start);
    harness.run_steps(2);
    let super::Status::Failed(message) = harness.state().session().status() else {
        panic!("{:?}", harness.state().session().status());
    };
    assert!(message.contains("no such sound card"), "{message}");
    harness.get_by_label_contains("Capture stopped:");
    harness.get_by_role_and_label(Role::Button, "Restart");
    assert_eq!(harness.state().session().dropped_samples(), 0);
}

#[test]
fn a_wav_file_replays_in_real_time_with_pause_and_seek() {
    use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
    use lumisurvey_core::sim::{AudioScenario, Beacon};

    let dir = std::env::temp_dir().join(format!("lumisurvey-gui-wav-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("capture.wav");
    let scenario = AudioScenario { seconds: 6.0, ..AudioScenario::new(Beacon::new("0x0042".parse().unwrap())) };
    write_wav(&path, &scenario.render(), 48_000, SampleFormat::Int(16)).unwrap();
    let mut harness = harness(Settings { source: SourceKind::Wav, ..Settings::default() });
    harness.state_mut().apply(SessionCommand::LoadWav(path.clone()));
    run_until(&mut harness, Duration::from_secs(20), |h| h.query_by_label("0x0042").is_some());
    harness.get_by_label_contains("capture.wav · 48000 Hz · 6.00 s");

    // Pause: the position holds still while time passes.
    harness.get_by_role_and_label(Role::Button, "Pause").click();
    harness.run_steps(2);
    let player = harness.state().session().wav().unwrap().player.clone();
    let held = player.position();
    std::thread::sleep(Duration::from_millis(300));
    harness.run_steps(2);
    assert_eq!(player.position(), held);
    // Seek to 2.5 s and play: it runs on from there in real time, as far as the time that passed.
    harness.state_mut().apply(SessionCommand::WavSeek(2.5));
    let played = Instant::now();
    harness.get_by_role_and_label(Role::Button, "Play").click();
    harness.run_steps(1);
    std::thread::sleep(Duration::from_millis(300));
    harness.run_steps(1);
    let (at_s, elapsed_s) = (player.position() as f64 / 48_000.0, played.elapsed().as_secs_f64());
    // The player wakes every 5 ms and may be a block (50 ms) behind.
    assert!(at_s > 2.5 + 0.2 && at_s <= 2.5 + elapsed_s + 0.06, "at {at_s} s after {elapsed_s} s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_looped_wav_shows_its_file_time_and_counts_no_bad_frame_at_the_seam() {
    use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
    use lumisurvey_core::sim::{AudioScenario, Beacon};

    let dir = std::env::temp_dir().join(format!("lumisurvey-gui-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("short.wav");
    // 0.52 s: 38.5 frames, so each seam cuts a frame and jumps the phase.
    let scenario = AudioScenario { seconds: 0.52, ..AudioScenario::new(Beacon::new("0x0042".parse().unwrap())) };
    write_wav(&path, &scenario.render(), 48_000, SampleFormat::Int(16)).unwrap();
    let mut harness = harness(Settings { source: SourceKind::Wav, wav_loop: true, ..Settings::default() });
    harness.state_mut().apply(SessionCommand::LoadWav(path.clone()));
    run_until(&mut harness, Duration::from_secs(30), |h| {
        h.state().session().wav().is_some_and(|w| w.player.loops() >= 5)
    });
    harness.run_steps(2);
    assert_eq!(
        harness.get_all_by_label_contains("of 0.52 s, loop ").count(),
        2,
        "in the source panel and over the plot"
    );
    let row = harness.state().session().table().rows.values().next().cloned().expect("0x0042 heard");
    assert!(row.frames_ok >= 100, "{row:?}");
    assert_eq!(row.frames_bad, 0, "5 seams, no bad frame counted: {row:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The real capture path (PulseAudio, ALSA's pulse plugin, cpal): the default input's sink is unloaded while
/// the window captures from it, and the window says the capture stopped, offering Restart.
#[test]
fn a_device_that_goes_away_shows_the_failure_and_offers_a_restart() {
    use std::process::{Command as Run, Stdio};
    let sh = |args: &[&str]| {
        Run::new("pactl")
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .output()
            .ok()
            .filter(|o| o.status.success())
    };
    if sh(&["info"]).is_none() {
        let started = Run::new("pulseaudio").args(["-D", "--exit-idle-time=-1"]).status();
        assert!(
            started.is_ok_and(|s| s.success()) || sh(&["info"]).is_some(),
            "cannot start PulseAudio (make test installs it)"
        );
    }
    // With no other source the server cannot move the stream elsewhere when its own goes: no fallback sink,
    // and none of the other tests' null sinks (they load theirs again).
    let _ = sh(&["unload-module", "module-always-sink"]);
    let modules = sh(&["list", "short", "modules"]).map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    for line in modules.unwrap_or_default().lines() {
        let fields: Vec<&str> = line.split('\t').collect();
        if fields.len() >= 3 && fields[1] == "module-null-sink" && fields[2].contains("sink_name=lumisurvey") {
            let _ = sh(&["unload-module", fields[0]]);
        }
    }
    let sink = "lumisurvey_gui_unplugged";
    let module = sh(&["load-module", "module-null-sink", &format!("sink_name={sink}")]).expect("a null sink");
    let module = String::from_utf8_lossy(&module.stdout).trim().to_owned();
    sh(&["set-default-source", &format!("{sink}.monitor")]).expect("the default source");

    let mut harness = harness(Settings { source: SourceKind::Device, device: None, ..Settings::default() });
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(10), |h| h.state().session().samples_seen() > 0);
    sh(&["unload-module", &module]).expect("the sink unloads");
    run_until(&mut harness, Duration::from_secs(6), |h| {
        matches!(h.state().session().status(), super::Status::Failed(_))
    });
    harness.run_steps(2);
    harness.get_by_label_contains("Capture stopped:");
    harness.get_by_role_and_label(Role::Button, "Restart");
    let _ = sh(&["load-module", "module-always-sink"]);
}

#[test]
fn the_menus_and_the_help_window_are_made_from_the_action_table() {
    use super::actions::{Action, Menu, key_text};
    use super::panels::menu::items;

    let mut harness = harness(Settings { source: SourceKind::Wav, ..Settings::default() });
    harness.run_steps(2);
    harness.get_by_label("File").click();
    harness.run_steps(2);
    // An item reads its text and its first key, both the table's.
    let item = |action: Action| {
        let spec = action.spec();
        spec.keys.first().map_or_else(|| spec.text.to_owned(), |k| format!("{} {}", spec.text, key_text(k)))
    };
    for action in items(Menu::File) {
        harness.get_by_label(&item(action));
    }
    harness.get_by_label("Open recent");
    let export = Action::Live(super::views::live::LiveAction::ExportWindowWav);
    assert!(harness.get_by_label(&item(export)).accesskit_node().is_disabled(), "nothing is frozen");
    harness.key_press(egui::Key::Escape);
    harness.run_steps(2);
    harness.get_by_label("Edit").click();
    harness.run_steps(2);
    let undo = Action::Survey(super::views::survey::SurveyAction::Undo);
    assert!(harness.get_by_label(&item(undo)).accesskit_node().is_disabled(), "nothing to undo");
    harness.key_press(egui::Key::Escape);
    harness.run_steps(2);
    harness.get_by_label("Help").click();
    harness.run_steps(2);
    harness.get_by_label("Guide and shortcuts").click();
    harness.run_steps(3);
    harness.get_by_label("Shortcuts");
    harness.get_by_label(&undo.keys_text().unwrap_or_default());
    harness.get_by_label(undo.spec().help);
}

#[test]
fn with_no_microphone_the_fallback_is_said_in_the_source_panel_and_the_plot_while_it_applies() {
    // "Microphone, else simulated" with a microphone that is not there: the simulator plays instead.
    let settings =
        Settings { source: SourceKind::Auto, device: Some("no such sound card".into()), ..Settings::default() };
    let mut harness = harness(settings);
    harness.state_mut().apply(SessionCommand::Start);
    run_until(&mut harness, Duration::from_secs(20), |h| h.query_by_label_contains("No microphone:").is_some());
    assert_eq!(harness.state().settings().source, SourceKind::Simulated);
    run_until(&mut harness, Duration::from_secs(20), |h| h.query_by_label("SIMULATED beacon").is_some());
    // Still said frames later, not only as a passing notice.
    harness.run_steps(5);
    harness.get_by_label_contains("so this is a simulated beacon");
    // Another source chosen: the fallback no longer applies.
    harness.get_by_role_and_label(Role::RadioButton, "WAV file").click();
    harness.run_steps(3);
    assert!(harness.query_by_label_contains("No microphone:").is_none());
    assert!(harness.query_by_label("SIMULATED beacon").is_none());
}

#[test]
fn a_small_window_starts_without_the_source_panel_and_f9_brings_it_back() {
    let mut small = Harness::builder().with_size(egui::vec2(1024.0, 640.0)).build_ui_state(
        |ui, app: &mut LumiApp| {
            app.logic(ui.ctx());
            app.show(ui);
        },
        LumiApp::with_data_dir(Settings::default(), std::env::temp_dir().join("lumisurvey-gui-tests-small")),
    );
    small.run_steps(2);
    assert!(small.query_by_role_and_label(Role::RadioButton, "Simulated beacon").is_none(), "hidden at 1024");
    small.key_press(egui::Key::F9);
    small.run_steps(2);
    small.get_by_role_and_label(Role::RadioButton, "Simulated beacon");
    assert_eq!(small.state().settings().source_panel, Some(true), "the choice is kept");
    // A wide window shows it from the start.
    let mut wide = harness(Settings::default());
    wide.run_steps(2);
    wide.get_by_role_and_label(Role::RadioButton, "Simulated beacon");
}

#[test]
fn the_theme_switch_changes_the_visuals_in_the_same_run() {
    let mut h = harness(Settings::default());
    h.run_steps(2);
    assert!(h.ctx.global_style().visuals.dark_mode);
    for (label, dark) in [("Light", false), ("Dark", true)] {
        h.get_by_label("View").click();
        h.run_steps(2);
        h.get_by_label(label).click();
        h.run_steps(1);
        assert_eq!(h.ctx.global_style().visuals.dark_mode, dark, "{label} at the next frame");
        h.key_press(egui::Key::Escape);
        h.run_steps(2);
    }
}

#[test]
fn the_window_icon_is_built_in_and_decodes() {
    let icon = super::window_icon().expect("the icon decodes");
    assert_eq!((icon.width, icon.height), (128, 128));
    assert_eq!(icon.rgba.len(), 128 * 128 * 4);
}
