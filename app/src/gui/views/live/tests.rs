//! The live view alone, over a canned session: a second of the simulator's beacon (a fixed seed) decoded
//! into a window and a table, no capture, jobs run as they start. Nothing waits on a clock.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
use lumisurvey_core::sim::{AudioScenario, Beacon};

use super::{LiveAction, LiveCommand, LiveView};
use crate::gui::actions::ActionStates;
use crate::gui::command::Command;
use crate::gui::context::{Context, Outbox};
use crate::gui::jobs::Spawner;
use crate::gui::session::data::{BeaconTable, Window};
use crate::gui::session::{Session, SessionCommand};
use crate::gui::settings::Settings;
use crate::gui::views::View;

/// The view, what it reads, and what it asked of the window.
struct Alone {
    view: LiveView,
    session: Session,
    settings: Settings,
    asked: Vec<Command>,
}

/// A second of beacon 0x1234 at 4000 chips/s, decoded as the capture's decode thread would.
fn canned_session() -> Session {
    let beacon = Beacon::new("0x1234".parse().unwrap());
    let samples = AudioScenario { seconds: 1.0, snr_db: Some(30.0), seed: 7, ..AudioScenario::new(beacon) }.render();
    let config = DecoderConfig::new(48_000.0).check().unwrap();
    let (mut detections, mut chips) = (Vec::new(), Vec::new());
    RobustDecoder::new(&config).push_traced(&samples, &mut detections, &mut chips);
    let mut table = BeaconTable::default();
    for d in &detections {
        table.add(d);
    }
    let window = Window { sample_rate_hz: 48_000.0, first_sample: 0, samples, chips, detections };
    Session::canned(window, table)
}

/// One frame as the window runs it: the view's logic and drawing, then its own commands applied.
fn frame(ui: &mut egui::Ui, a: &mut Alone) {
    let jobs = Spawner::inline();
    let mut out = Outbox::default();
    let mut cx = Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out };
    a.view.logic(&mut cx);
    a.view.ui(ui, &mut cx);
    let (commands, _, _) = out.take();
    for command in commands {
        match command {
            Command::Live(c) => {
                let mut out = Outbox::default();
                a.view.apply(
                    c,
                    &mut Context { session: &a.session, settings: &mut a.settings, jobs: &jobs, out: &mut out },
                );
                a.asked.extend(out.take().0);
            }
            Command::App(_) | Command::Session(_) | Command::Survey(_) | Command::Localize(_) => a.asked.push(command),
        }
    }
}

fn harness() -> Harness<'static, Alone> {
    let settings = Settings { window_s: 0.1, ..Settings::default() };
    let alone = Alone { view: LiveView::default(), session: canned_session(), settings, asked: Vec::new() };
    Harness::new_ui_state(frame, alone)
}

#[test]
fn live_it_shows_the_measured_chip_rate_and_no_level_without_samples() {
    let mut h = harness();
    h.run_steps(2);
    let rate = h.get_by_label_contains("chip rate");
    let text = rate.accesskit_node().value().unwrap_or_default();
    assert!(text.ends_with("chips/s") && !text.contains("nominal"), "{text}");
    let hz: f64 = text.trim_start_matches("chip rate ").trim_end_matches(" chips/s").parse().unwrap();
    assert!((hz - 4000.0).abs() < 4.0, "{hz}");
    h.get_by_role_and_label(Role::Button, "Record");
    assert!(h.query_by_label("CLIP").is_none(), "-20 dBFS does not clip");
    // The canned session runs no capture: however loud the last samples, no samples come now.
    h.get_by_label("no signal");
    assert!(h.query_by_label_contains("peak").is_none(), "no peak level is claimed without samples");
}

#[test]
fn frozen_it_is_the_debugger_with_the_frames_and_the_cursors() {
    let mut h = harness();
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Freeze").click();
    h.run_steps(2);
    // No capture: the whole canned second is frozen, and analysed at once.
    h.get_by_label_contains("Frozen: 1.00 s from 0.000 s, 48000 samples at 48000 Hz");
    let frames = h.state().view.frozen().map(|f| f.frames().len()).unwrap_or_default();
    assert!(frames >= 60, "1 s holds 74 frames of 13.5 ms: {frames}");
    h.get_by_label(&format!("Frames and bits ({frames})"));
    let lines = h.get_all_by_label_contains("CRC ok").count();
    assert_eq!(lines, frames, "a line a frame, every CRC good");
    assert!(h.query_by_label_contains("CRC bad").is_none());

    h.get_by_role_and_label(Role::SpinButton, "Cursor A").set_value_accesskit(0.2);
    h.run_steps(1);
    h.get_by_role_and_label(Role::SpinButton, "Cursor B").set_value_accesskit(0.225);
    h.run_steps(2);
    let reading = h.get_by_label_contains("Δt =");
    let text = reading.accesskit_node().value().unwrap_or_default();
    assert!(text.contains("Δt = 25.0 ms") && text.contains("1200 samples"), "{text}");

    let mut states = ActionStates::default();
    h.state().view.action_states(&mut states);
    assert_eq!(states.get(LiveAction::FreezeOrResume.into()).text.as_deref(), Some("Resume"));
    assert!(states.is_enabled(LiveAction::ExportBits.into()));

    h.get_by_role_and_label(Role::Button, "Resume").click();
    h.run_steps(2);
    assert!(h.state().view.frozen().is_none());
    h.get_by_role_and_label(Role::Button, "Freeze");
}

#[test]
fn frozen_the_chip_rate_is_guessed_and_used() {
    let mut h = harness();
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Freeze").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Guess chip rate").click();
    h.run_steps(2);
    let guess = h.state().view.frozen().and_then(|f| f.guessed_chip_rate_hz).flatten().expect("a guess");
    assert!((guess - 4000.0).abs() < 8.0, "{guess}");
    h.get_by_label(&format!("{guess:.1} chips/s"));
    h.get_by_role_and_label(Role::Button, "Use it").click();
    h.run_steps(1);
    assert_eq!(h.state().settings.chip_rate_hz, guess.round());
    assert_eq!(h.state().asked, [Command::Session(SessionCommand::Restart)], "the capture restarts at the new rate");
}

#[test]
fn the_window_length_keys_stay_in_range() {
    let mut a = Alone {
        view: LiveView::default(),
        session: Session::default(),
        settings: Settings::default(),
        asked: Vec::new(),
    };
    let (lo, hi) = crate::gui::settings::WINDOW_RANGE_S;
    for (command, end) in [(LiveCommand::LongerWindow, hi), (LiveCommand::ShorterWindow, lo)] {
        for _ in 0..20 {
            let mut cx = Context {
                session: &a.session,
                settings: &mut a.settings,
                jobs: &Spawner::inline(),
                out: &mut Outbox::default(),
            };
            a.view.apply(command, &mut cx);
        }
        assert_eq!(a.settings.window_s, end);
    }
}
