//! The live view: the scrolling waveform with the decoder's chips and frames over it, the window length,
//! the level meter with its clipping light, the measured chip rate, freeze and record. Frozen, it is the
//! decode debugger ([`debugger`]) over a window held still ([`frozen`]), analysed by a job.

pub mod debugger;
pub mod frozen;
#[cfg(test)]
mod tests;

use egui::Key;
use lumisurvey_core::audio::MoreChipRates;
use lumisurvey_core::audio::wav::{SampleFormat, write_wav};

use crate::gui::actions::{Action, ActionStates, Menu, Spec, ctrl, plain};
use crate::gui::context::{Context, Outbox};
use crate::gui::jobs::Latest;
use crate::gui::session::data::{BeaconTable, Meter, Reading};
use crate::gui::session::{SessionAction, SessionCommand, decoder_config, export_path};
use crate::gui::settings::{Settings, SourceKind, WINDOW_RANGE_S};
use crate::gui::theme::Palette;
use crate::gui::views::View;
use crate::gui::widgets::waveform::{Gesture, Shown, SteadyRange, peak_between, waveform_ui};
use debugger::Debugger;
use frozen::{Analysis, Frozen, guess_chip_rates};

/// The meter's scale, dBFS.
const METER_FLOOR_DBFS: f64 = -60.0;
/// A frozen window holds at least this much, seconds.
const FREEZE_MIN_S: f64 = 0.5;

/// What the live view is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use]
pub enum LiveCommand {
    Freeze,
    Resume,
    FreezeOrResume,
    GuessChipRate,
    /// Decode at this chip rate from now on (the guess), restarting the capture.
    /// The chip rates to decode: the strongest, and those after it.
    UseChipRates(f64, MoreChipRates),
    ExportWindowWav,
    ExportBits,
    /// Twice or half the window, within its range.
    LongerWindow,
    ShorterWindow,
    /// The debugger shows the time between its cursors.
    ZoomToCursors,
    /// The debugger shows the whole frozen window; the live plot's amplitude follows the level again.
    Fit,
    /// Freezes, then moves the debugger's view as the mouse did (a pan or a zoom to a range over the live
    /// plot looks back at what just passed).
    FreezeThen(Gesture),
}

/// The live view's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LiveAction {
    FreezeOrResume,
    GuessChipRate,
    ExportWindowWav,
    ExportBits,
    LongerWindow,
    ShorterWindow,
    ZoomToCursors,
    Fit,
}

impl LiveAction {
    pub const ALL: &[Self] = &[
        Self::FreezeOrResume,
        Self::GuessChipRate,
        Self::ExportWindowWav,
        Self::ExportBits,
        Self::LongerWindow,
        Self::ShorterWindow,
        Self::ZoomToCursors,
        Self::Fit,
    ];

    pub fn spec(self) -> Spec {
        match self {
            Self::FreezeOrResume => Spec::new("Freeze", "freeze the view / resume", LiveCommand::FreezeOrResume)
                .keys(const { &[plain(Key::Space)] })
                .in_menu(Menu::View, 10),
            Self::GuessChipRate => {
                Spec::new("Guess chip rate", "guess the chip rate of the frozen window", LiveCommand::GuessChipRate)
                    .keys(const { &[ctrl(Key::G)] })
            }
            Self::ExportWindowWav => {
                Spec::new("Export window as WAV", "export the frozen window as WAV", LiveCommand::ExportWindowWav)
                    .keys(const { &[ctrl(Key::E)] })
                    .in_menu(Menu::File, 11)
            }
            Self::ExportBits => {
                Spec::new("Export bits as text", "export the frozen window's bits as text", LiveCommand::ExportBits)
                    .keys(const { &[ctrl(Key::B)] })
                    .in_menu(Menu::File, 12)
            }
            Self::LongerWindow => Spec::new("Longer window", "a longer window", LiveCommand::LongerWindow)
                .keys(const { &[plain(Key::Plus), plain(Key::Equals)] }),
            Self::ShorterWindow => Spec::new("Shorter window", "a shorter window", LiveCommand::ShorterWindow)
                .keys(const { &[plain(Key::Minus)] }),
            Self::ZoomToCursors => Spec::new(
                "Zoom to cursors",
                "show the time between the frozen window's cursors",
                LiveCommand::ZoomToCursors,
            )
            .keys(const { &[plain(Key::Z)] }),
            Self::Fit => Spec::new(
                "Fit",
                "show the whole frozen window; the amplitude follows the level again",
                LiveCommand::Fit,
            )
            .keys(const { &[plain(Key::F)] }),
        }
    }
}

/// The live view's state: the frozen window, if any, and the jobs working on it.
#[derive(Debug, Default)]
pub struct LiveView {
    frozen: Option<Frozen>,
    /// Freezes so far: the key of the jobs on the frozen window, so that one of an earlier freeze is dropped.
    freezes: u64,
    analysis: Latest<u64, Analysis>,
    guess: Latest<u64, Vec<f64>>,
    debugger: Debugger,
    scratch: Vec<[f64; 2]>,
    /// The live plot's amplitude: following the level, or fixed by Ctrl+wheel.
    steady: SteadyRange,
    fixed_half: Option<f64>,
}

impl LiveView {
    pub fn frozen(&self) -> Option<&Frozen> {
        self.frozen.as_ref()
    }

    pub fn apply(&mut self, command: LiveCommand, cx: &mut Context<'_>) {
        match command {
            LiveCommand::Freeze => self.freeze(cx),
            LiveCommand::Resume => self.resume(),
            LiveCommand::FreezeOrResume if self.frozen.is_some() => self.resume(),
            LiveCommand::FreezeOrResume => self.freeze(cx),
            LiveCommand::GuessChipRate => {
                let Some(f) = &mut self.frozen else { return };
                let window = f.window.clone();
                let (mode, cancellations) = (cx.settings.mode, decoder_config(cx.settings).cancellations);
                self.guess.start(cx.jobs, "chip rate guess", self.freezes, move |_| {
                    Some(guess_chip_rates(&window, mode, cancellations))
                });
                f.guessing = true;
            }
            LiveCommand::UseChipRates(first, more) => {
                cx.settings.chip_rate_hz = first.round();
                cx.settings.more_chip_rates_hz = more.as_slice().iter().map(|r| r.round()).collect();
                cx.out.ask(SessionCommand::Restart);
            }
            LiveCommand::ExportWindowWav => self.export_window_wav(cx.settings, cx.out),
            LiveCommand::ExportBits => self.export_bits(cx.settings, cx.out),
            LiveCommand::LongerWindow => cx.settings.window_s = (cx.settings.window_s * 2.0).min(WINDOW_RANGE_S.1),
            LiveCommand::ShorterWindow => cx.settings.window_s = (cx.settings.window_s / 2.0).max(WINDOW_RANGE_S.0),
            LiveCommand::ZoomToCursors => {
                if let Some(f) = &self.frozen {
                    self.debugger.zoom_to_cursors(f);
                }
            }
            LiveCommand::Fit => match &self.frozen {
                Some(f) => self.debugger.apply(Gesture::Fit, f),
                None => self.fixed_half = None,
            },
            LiveCommand::FreezeThen(gesture) => {
                self.freeze(cx);
                if let Some(f) = &self.frozen {
                    self.debugger.view.fixed_half = self.fixed_half;
                    self.debugger.apply(gesture, f);
                }
            }
        }
    }

    /// Holds more than the view shows, so that whole frames around it can be panned to; the analysis
    /// follows as a job.
    fn freeze(&mut self, cx: &mut Context<'_>) {
        let window = cx.session.copy_last(cx.settings.window_s.max(FREEZE_MIN_S));
        if window.samples.is_empty() {
            return;
        }
        self.freezes += 1;
        let frozen = Frozen::new(window, cx.settings.mode);
        self.debugger.reset(&frozen.window, cx.settings.window_s);
        let (window, decoder) = (frozen.window.clone(), decoder_config(cx.settings));
        self.analysis
            .start(cx.jobs, "freeze analysis", self.freezes, move |cancel| Analysis::of(&window, &decoder, cancel));
        self.guess.cancel();
        self.frozen = Some(frozen);
    }

    fn resume(&mut self) {
        self.frozen = None;
        self.analysis.cancel();
        self.guess.cancel();
    }

    fn export_window_wav(&self, settings: &Settings, out: &mut Outbox) {
        let Some(f) = &self.frozen else { return };
        let rate = f.window.sample_rate_hz.round() as u32;
        let written = export_path(settings, "window", "wav").and_then(|path| {
            write_wav(&path, &f.window.samples, rate, SampleFormat::Float32)?;
            Ok(path)
        });
        match written {
            Ok(path) => out.say(format!("Saved the window to {}", path.display())),
            Err(e) => out.warn(format!("{e:#}")),
        }
    }

    fn export_bits(&self, settings: &Settings, out: &mut Outbox) {
        let Some(f) = &self.frozen else { return };
        if f.analysis.is_none() {
            out.warn("The frozen window's frames are still being found: export its bits in a moment.");
            return;
        }
        let written = export_path(settings, "bits", "txt").and_then(|path| {
            crate::files::write_atomically(&path, f.bits_text().as_bytes())?;
            Ok(path)
        });
        match written {
            Ok(path) => out.say(format!("Saved the bits to {}", path.display())),
            Err(e) => out.warn(format!("{e:#}")),
        }
    }
}

impl View for LiveView {
    /// The jobs' results, when they are for the window frozen now.
    fn logic(&mut self, cx: &mut Context<'_>) {
        let Some(frozen) = &mut self.frozen else { return };
        if let Some(analysis) = self.analysis.take(&self.freezes) {
            frozen.analysis = Some(analysis);
        }
        if let Some(guess) = self.guess.take(&self.freezes) {
            let none = guess.is_empty();
            frozen.guessed_chip_rates_hz = Some(guess);
            if none {
                cx.out.warn("No chip rate stands out in this window.");
            }
        }
        frozen.guessing = self.guess.is_running();
    }

    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        egui::CentralPanel::default().show(ui, |ui| match &self.frozen {
            Some(frozen) => self.debugger.ui(ui, frozen, &mut self.scratch, cx.out),
            None => self.live_ui(ui, cx),
        });
    }

    fn holds_still(&self) -> bool {
        self.frozen.is_some()
    }

    fn action_states(&self, states: &mut ActionStates) {
        let frozen = self.frozen.as_ref();
        if frozen.is_some() {
            states.set_text(LiveAction::FreezeOrResume, "Resume");
        }
        states.enable_if(LiveAction::GuessChipRate, frozen.is_some());
        states.enable_if(LiveAction::ExportWindowWav, frozen.is_some());
        states.enable_if(LiveAction::ExportBits, frozen.is_some_and(|f| f.analysis.is_some()));
        states.enable_if(LiveAction::ZoomToCursors, frozen.is_some());
    }
}

/// What the mouse does over the live plot, said under it and in the Help window.
pub const MOUSE_HINT: &str = "wheel: window length · Ctrl+wheel: amplitude · Shift+wheel, drag or right-drag: freeze and look back · double-click: amplitude follows the level";

impl LiveView {
    /// The toolbar over the scrolling waveform, the waveform, and the hint.
    fn live_ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        let session = cx.session;
        ui.horizontal_wrapped(|ui| {
            let freeze = Action::Live(LiveAction::FreezeOrResume);
            if ui.button("Freeze").on_hover_text(freeze.hover_text()).clicked() {
                cx.out.ask(LiveCommand::Freeze);
            }
            let recording = session.is_recording();
            let button = egui::Button::new(if recording { "Stop recording" } else { "Record" }).selected(recording);
            if ui.add(button).on_hover_text(Action::Session(SessionAction::ToggleRecording).hover_text()).clicked() {
                cx.out.ask(SessionCommand::ToggleRecording);
            }
            ui.separator();
            let (lo, hi) = WINDOW_RANGE_S;
            ui.add(
                egui::Slider::new(&mut cx.settings.window_s, lo..=hi)
                    .logarithmic(true)
                    .text("window")
                    .custom_formatter(|s, _| format_duration(s)),
            );
            ui.separator();
            meter_ui(ui, session.meter(), session.now_s(), session.is_delivering(cx.settings));
            ui.separator();
            chip_rate_ui(ui, session.table(), cx.settings);
            if let (Some(wav), SourceKind::Wav) = (session.wav(), cx.settings.source) {
                ui.separator();
                ui.label(wav.player.file_time_text(wav)).on_hover_text(
                    "the plot's time is the capture's, counted from the replay's start; bad frames at a loop's seam are not counted",
                );
            }
        });
        ui.label(egui::RichText::new(MOUSE_HINT).color(Palette::of(ui).dim).small());
        self.scrolling_ui(ui, cx);
    }

    /// The last `window_s` of the capture, following it; the amplitude steady.
    fn scrolling_ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        let (live, settings) = (cx.session.window(), &*cx.settings);
        let (to, from) = (live.end_s(), live.end_s() - settings.window_s);
        let peak = peak_between(live, from, to);
        let half = self.fixed_half.unwrap_or_else(|| self.steady.follow(peak, cx.session.now_s()));
        let shown = Shown {
            from_s: from,
            to_s: to,
            half,
            cursors: None,
            selected: None,
            height: ui.available_height().max(160.0),
        };
        let frames = lumisurvey_core::audio::frame_marks(
            &live.chips,
            &live.detections,
            live.sample_rate_hz,
            settings.pattern_bits,
            0.0,
        );
        let response = waveform_ui(ui, "live", (live, None), &frames, shown, &mut self.scratch);
        if let Some(what) = simulated(settings.source) {
            // Said in the plot itself, where a screenshot or a glance at the trace cannot miss it.
            let top_right = response.signal_rect.right_top() + egui::vec2(-12.0, 6.0);
            let rect = egui::Rect::from_min_max(top_right - egui::vec2(200.0, 0.0), top_right + egui::vec2(0.0, 20.0));
            let text = egui::RichText::new(what).size(15.0).color(Palette::of(ui).warning);
            ui.put(rect, egui::Label::new(text).halign(egui::Align::RIGHT));
        }
        for gesture in response.gestures {
            match gesture {
                Gesture::ZoomTime { factor, .. } => {
                    let (lo, hi) = WINDOW_RANGE_S;
                    cx.settings.window_s = (cx.settings.window_s * factor).clamp(lo, hi);
                }
                Gesture::ZoomAmplitude { factor } => self.fixed_half = Some((half * factor).clamp(1e-6, 1e3)),
                Gesture::Fit => self.fixed_half = None,
                Gesture::PanTime { .. } | Gesture::BoxTime { .. } => cx.out.ask(LiveCommand::FreezeThen(gesture)),
                Gesture::Click { .. } => {}
            }
        }
    }
}

fn chip_rate_ui(ui: &mut egui::Ui, table: &BeaconTable, settings: &Settings) {
    match table.latest_chip_rate_hz() {
        Some(hz) => ui.label(format!("chip rate {hz:.1} chips/s")),
        None => ui.label(format!("chip rate {:.0} chips/s (nominal)", settings.chip_rate_hz)),
    };
}

/// What the plot says of a simulated source.
pub fn simulated(source: SourceKind) -> Option<&'static str> {
    match source {
        SourceKind::Simulated => Some("SIMULATED beacon"),
        SourceKind::Walk => Some("SIMULATED walk"),
        SourceKind::Auto | SourceKind::Device | SourceKind::Wav => None,
    }
}

/// The level meter and the clip light. The meter is the input's peak sample; the beacon table's amplitude is
/// each beacon's on-off swing, a different measure: both say so on hover.
fn meter_ui(ui: &mut egui::Ui, meter: &Meter, now_s: f64, delivering: bool) {
    let palette = Palette::of(ui);
    ui.label("level");
    let (fraction, colour, text, hover) = match meter.reading(delivering) {
        Reading::NoSignal => {
            (0.0, palette.dim, "no signal".to_owned(), "no samples are coming from the source".to_owned())
        }
        Reading::Silence => {
            (0.0, palette.dim, "silence".to_owned(), "every sample is zero: a muted or unplugged input".to_owned())
        }
        Reading::Level { peak_dbfs, rms_dbfs } => (
            ((peak_dbfs - METER_FLOOR_DBFS) / -METER_FLOOR_DBFS).clamp(0.0, 1.0) as f32,
            if peak_dbfs > -6.0 { palette.meter_hot } else { palette.meter },
            format!("peak {peak_dbfs:.1} dBFS"),
            format!(
                "the input's highest sample over the last 100 ms (RMS {rms_dbfs:.1} dBFS), 0 dBFS being full scale; the beacon table's amplitude is each beacon's on-off swing, another measure"
            ),
        ),
    };
    ui.add(egui::ProgressBar::new(fraction).desired_width(120.0).fill(colour).text(text)).on_hover_text(hover);
    let clipping = meter.is_clipping(now_s);
    let (rect, response) = ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
    let fill = if clipping { palette.clip } else { palette.clip.gamma_multiply(0.15) };
    ui.painter().circle(rect.center(), 5.5, fill, egui::Stroke::new(1.0, palette.dim));
    response.on_hover_text("lit for 2 s after a sample reaches full scale");
    if clipping {
        ui.colored_label(palette.clip, "CLIP");
    } else {
        ui.colored_label(palette.dim, "clip");
    }
}

/// `12.5 ms`, `1.20 s`.
pub fn format_duration(seconds: f64) -> String {
    if seconds < 1.0 { format!("{:.1} ms", seconds * 1e3) } else { format!("{seconds:.2} s") }
}
