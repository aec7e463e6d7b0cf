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
use crate::gui::session::data::{BeaconTable, Window};
use crate::gui::session::{Session, SessionCommand};
use crate::gui::settings::Settings;
use crate::gui::views::{View, alone};

type Alone = alone::Alone<LiveView>;

/// A second of beacon 0x1234 at 4000 chips/s, decoded as the capture's decode thread would.
fn canned_session() -> Session {
    canned_session_with(|_| {})
}

/// The canned second, `hurt` on the way to the decoder.
fn canned_session_with(hurt: impl FnOnce(&mut [f32])) -> Session {
    let beacon = Beacon::new("0x1234".parse().unwrap());
    let mut samples =
        AudioScenario { seconds: 1.0, snr_db: Some(30.0), seed: 7, ..AudioScenario::new(beacon) }.render();
    hurt(&mut samples);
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

fn harness() -> Harness<'static, Alone> {
    let settings = Settings { window_s: 0.1, ..Settings::default() };
    Alone::new(LiveView::default(), canned_session(), settings).harness_from(Harness::builder())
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
    h.get_by_label(&format!("Frames ({frames} good, 0 CRC bad)"));
    let lines = h.get_all_by_label_contains("CRC ok").count();
    assert_eq!(lines, frames, "a line a frame, every CRC good");
    assert!(h.query_by_label_contains("CRC bad ").is_none());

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
    let rates = h.state().view.frozen().and_then(|f| f.guessed_chip_rates_hz.clone()).expect("a guess");
    assert_eq!(rates.len(), 1, "{rates:?}");
    let guess = rates[0];
    assert!((guess - 4000.0).abs() < 8.0, "{guess}");
    h.get_by_label(&format!("{guess:.1} chips/s"));
    h.get_by_role_and_label(Role::Button, "Use it").click();
    h.run_steps(1);
    assert_eq!(h.state().settings.chip_rate_hz, guess.round());
    assert_eq!(h.state().settings.more_chip_rates_hz, [] as [f64; 0], "one rate found, no other");
    assert_eq!(h.state().asked, [Command::Session(SessionCommand::Restart)], "the capture restarts at the new rate");
}

#[test]
fn the_window_length_keys_stay_in_range() {
    let mut a = Alone::new(LiveView::default(), Session::default(), Settings::default());
    let (lo, hi) = crate::gui::settings::WINDOW_RANGE_S;
    for (command, end) in [(LiveCommand::LongerWindow, hi), (LiveCommand::ShorterWindow, lo)] {
        for _ in 0..20 {
            a.apply(command);
        }
        assert_eq!(a.settings.window_s, end);
    }
}

/// The harness frozen on the canned second, drawn at a size where the plot has room.
fn frozen_harness(session: Session) -> Harness<'static, Alone> {
    let settings = Settings { window_s: 0.1, ..Settings::default() };
    let builder = Harness::builder().with_size(egui::vec2(1280.0, 800.0)).with_step_dt(1.0 / 60.0);
    let mut h = Alone::new(LiveView::default(), session, settings).harness_from(builder);
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Freeze").click();
    h.run_steps(3);
    h
}

fn wheel(h: &Harness<'_, Alone>, notches: f32, modifiers: egui::Modifiers) {
    let rect = h.state().view.debugger.signal_rect.expect("the plot was drawn");
    h.hover_at(rect.center());
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Line,
        delta: egui::vec2(0.0, notches),
        phase: egui::TouchPhase::Move,
        modifiers,
        source: egui::MouseWheelSource::Wheel,
    });
}

#[test]
fn frozen_the_wheel_zooms_time_and_ctrl_wheel_the_amplitude() {
    let mut h = frozen_harness(canned_session());
    h.run_steps(1);
    let before = h.state().view.debugger.view;
    wheel(&h, 2.0, egui::Modifiers::NONE);
    h.run_steps(2);
    let after = h.state().view.debugger.view;
    assert!(after.span_s() < 0.7 * before.span_s(), "{before:?} -> {after:?}");
    assert_eq!(after.fixed_half, None, "the amplitude is left alone");
    let centre = 0.5 * (before.from_s + before.to_s);
    assert!((after.from_s..after.to_s).contains(&centre), "zoomed around the pointer: {after:?}");

    wheel(&h, 1.0, egui::Modifiers::CTRL);
    h.run_steps(2);
    let amp = h.state().view.debugger.view;
    assert_eq!((amp.from_s, amp.to_s), (after.from_s, after.to_s), "the time is left alone");
    assert!(amp.fixed_half.is_some(), "{amp:?}");

    wheel(&h, 1.0, egui::Modifiers::SHIFT);
    h.run_steps(2);
    let panned = h.state().view.debugger.view;
    assert!((panned.span_s() - amp.span_s()).abs() < 1e-9 && panned.from_s < amp.from_s, "{panned:?}");

    // A double-click fits, and leaves the cursors where they were.
    let cursors = |h: &Harness<'_, Alone>| (h.state().view.debugger.cursor_a_s, h.state().view.debugger.cursor_b_s);
    let (a, b) = cursors(&h);
    let rect = h.state().view.debugger.signal_rect.unwrap();
    h.run_steps(30); // half a second since the last click (Freeze's), so these two make a double-click
    for _ in 0..2 {
        h.hover_at(rect.left_center() + egui::vec2(40.0, 0.0));
        h.event(egui::Event::PointerButton {
            pos: rect.left_center() + egui::vec2(40.0, 0.0),
            button: egui::PointerButton::Primary,
            pressed: true,
            modifiers: egui::Modifiers::NONE,
        });
        h.event(egui::Event::PointerButton {
            pos: rect.left_center() + egui::vec2(40.0, 0.0),
            button: egui::PointerButton::Primary,
            pressed: false,
            modifiers: egui::Modifiers::NONE,
        });
        h.step();
    }
    h.run_steps(1);
    let fitted = h.state().view.debugger.view;
    assert_eq!((fitted.from_s, fitted.to_s, fitted.fixed_half), (0.0, 1.0, None), "{fitted:?}");
    assert_eq!(cursors(&h), (a, b), "the double-click moved no cursor");
}

#[test]
fn frozen_a_click_on_a_listed_frame_centres_and_selects_it() {
    let mut h = frozen_harness(canned_session());
    let (start, end) = {
        let f = &h.state().view.frozen().expect("frozen").frames()[5];
        (f.start_sample / 48_000.0, f.end_sample / 48_000.0)
    };
    h.get_by_label_contains(&format!("{start:10.6} s")).click();
    h.run_steps(2);
    let d = h.state().view.debugger;
    assert_eq!(d.selected, Some(5));
    assert!((0.5 * (d.view.from_s + d.view.to_s) - 0.5 * (start + end)).abs() < 1e-6, "{:?}", d.view);
}

#[test]
fn frozen_the_list_holds_only_the_frames_inside_the_window() {
    // A window from 0.3 s to 0.8 s whose decoder state holds the whole second's frames, as a capture's
    // copy holds those cut by its start.
    let mut session = canned_session();
    let window = session.window().clone();
    let (a, b) = (14_400usize, 38_400usize);
    let cut = Window { first_sample: a as u64, samples: window.samples[a..b].to_vec(), ..window };
    session = Session::canned(cut, BeaconTable::default());
    let h = frozen_harness(session);
    let frozen = h.state().view.frozen().expect("frozen");
    let frames = frozen.frames();
    assert!(frames.len() >= 30, "{} frames", frames.len());
    for f in frames {
        assert!(f.start_sample >= a as f64 - 0.5 && f.end_sample <= b as f64 + 0.5, "{f:?} is outside");
    }
    let listed = h.get_all_by_label_contains("CRC ok").count();
    assert_eq!(listed, frames.len());
}

#[test]
fn frozen_a_frame_with_a_bit_turned_over_is_listed_bad_with_the_bit_marked() {
    // Bit 5 of the frame at 0.5 s turned over (both chips): the CRC fails there and nowhere else.
    let clean = canned_session();
    let f = clean.window().detections.iter().find(|d| d.t_s > 0.5).expect("a frame after 0.5 s").t_s;
    let chip = 12.0;
    let start = (f * 48_000.0 + (6.0 + 2.0 * 5.0) * chip).round() as usize;
    let h = frozen_harness(canned_session_with(|s| s[start..start + 24].iter_mut().for_each(|x| *x = -*x)));
    let frozen = h.state().view.frozen().expect("frozen");
    let bad: Vec<_> = frozen.frames().iter().filter(|f| !f.crc_ok).collect();
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert_eq!(bad[0].wrong_bits, vec![5]);
    assert_eq!(bad[0].id_text(), "0x1634", "0x1234 with bit 5 turned over");
    h.get_by_label_contains("1 bit off the nearest good frame");
    h.get_by_label_contains("CRC bad  ");
}
