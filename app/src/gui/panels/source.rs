//! The source panel: where the samples come from (an input device, the simulated beacon, a WAV file), how
//! they are decoded, and the start and stop buttons.

use std::path::PathBuf;

use lumisurvey_core::audio::{CHIP_RATE_LIMITS_HZ, MAX_CHIP_RATES};
use lumisurvey_core::frame::{CHIP_RATE_RANGE_HZ, Mode};

use crate::capture::{DeviceInfo, WavSource};
use crate::gui::actions::Action;
use crate::gui::panels::devices::{self, Group};
use crate::gui::session::{Session, SessionAction, SessionCommand};
use crate::gui::settings::{Settings, SourceKind};
use crate::gui::theme::Palette;
use crate::words;

/// Sample rates offered, where the device supports them.
const COMMON_RATES_HZ: [u32; 8] = [8_000, 16_000, 22_050, 32_000, 44_100, 48_000, 96_000, 192_000];

/// The panel's own state: the text of the WAV path field.
#[derive(Debug, Clone, Default)]
pub struct SourcePanel {
    wav_path: String,
}

impl SourcePanel {
    pub fn new(settings: &Settings) -> Self {
        Self { wav_path: settings.wav_path.as_ref().map(|p| p.display().to_string()).unwrap_or_default() }
    }

    /// Shows `path` in the path field (after the file dialog chose it).
    pub fn set_wav_path(&mut self, path: &std::path::Path) {
        self.wav_path = path.display().to_string();
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, settings: &mut Settings, session: &Session) -> Option<SessionCommand> {
        let mut command = None;
        let restart = Action::Session(SessionAction::Restart).hover_text();
        ui.heading("Source");
        let before = settings.source;
        for kind in SourceKind::ALL {
            ui.radio_value(&mut settings.source, kind, kind.label());
        }
        if settings.source != before {
            command = Some(SessionCommand::Restart);
        }
        if let (Some(why), SourceKind::Simulated) = (session.fallback(), settings.source) {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("No microphone: {why}, so this is a simulated beacon. Choose Input device to try again."),
            );
        }
        ui.horizontal(|ui| {
            if session.is_capturing() {
                if ui.button("Stop").clicked() {
                    command = Some(SessionCommand::Stop);
                }
                if ui.button("Restart").on_hover_text(&restart).clicked() {
                    command = Some(SessionCommand::Restart);
                }
            } else if ui.button("Start").on_hover_text(&restart).clicked() {
                command = Some(SessionCommand::Start);
            }
        });
        ui.separator();
        let section = match settings.source {
            SourceKind::Auto | SourceKind::Device => device_ui(ui, settings, session.devices()),
            SourceKind::Simulated => simulated_ui(ui, settings),
            SourceKind::Wav => self.wav_ui(ui, settings, session.wav()),
            SourceKind::Walk => {
                ui.label("A simulated walk through the Localize view's survey: every lamp it lists summed at a moving photodiode, decoded as a recording is.");
                None
            }
        };
        ui.separator();
        let decoder = decoder_ui(ui, settings);
        section.or(decoder).or(command)
    }

    fn wav_ui(
        &mut self,
        ui: &mut egui::Ui,
        settings: &mut Settings,
        wav: Option<&WavSource>,
    ) -> Option<SessionCommand> {
        let mut command = None;
        ui.label("WAV file (16, 24 or 32-bit; the channel below):");
        let field = ui.add(egui::TextEdit::singleline(&mut self.wav_path).hint_text("/path/to/capture.wav"));
        let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        ui.horizontal(|ui| {
            if (ui.button("Load").clicked() || entered) && !self.wav_path.trim().is_empty() {
                command = Some(SessionCommand::LoadWav(PathBuf::from(self.wav_path.trim())));
            }
            if ui.button("Open...").on_hover_text(Action::Session(SessionAction::ChooseWav).hover_text()).clicked() {
                command = Some(SessionCommand::ChooseWav);
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("Channel");
            ui.add(egui::DragValue::new(&mut settings.channel).range(0..=31)).labelled_by(label.id);
        });
        let Some(wav) = wav else { return command };
        ui.label(format!(
            "{} · {} Hz · {:.2} s",
            wav.path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            wav.sample_rate_hz,
            wav.duration_s()
        ));
        let player = &wav.player;
        ui.horizontal(|ui| {
            let paused = player.is_paused();
            if ui.button(if paused { "Play" } else { "Pause" }).clicked() {
                command = Some(SessionCommand::WavPause(!paused));
            }
            let mut looping = player.is_looping();
            if ui.checkbox(&mut looping, "Loop").changed() {
                command = Some(SessionCommand::WavLoop(looping));
            }
        });
        let mut position_s = player.position() as f64 / f64::from(wav.sample_rate_hz);
        let slider = egui::Slider::new(&mut position_s, 0.0..=wav.duration_s()).suffix(" s").text("position");
        if ui.add(slider).changed() {
            command = Some(SessionCommand::WavSeek(position_s));
        }
        ui.label(player.file_time_text(wav));
        if player.has_ended() {
            ui.label("At the end: press Play after seeking, or tick Loop.");
        }
        command
    }
}

fn device_ui(
    ui: &mut egui::Ui,
    settings: &mut Settings,
    devices: Option<&Result<Vec<DeviceInfo>, String>>,
) -> Option<SessionCommand> {
    let mut command = None;
    ui.horizontal(|ui| {
        ui.label("Input devices");
        if ui.button("List").clicked() {
            command = Some(SessionCommand::RefreshDevices);
        }
    });
    let list = match devices {
        None => {
            ui.label("Press List to see the inputs and what they support.");
            &[][..]
        }
        Some(Err(e)) => {
            ui.colored_label(Palette::of(ui).warning, e);
            &[][..]
        }
        Some(Ok(list)) => list.as_slice(),
    };
    let before = (settings.device.clone(), settings.sample_rate_hz, settings.channel);
    device_combo_ui(ui, settings, list);
    // The device as saved: by ID, or by name (settings from before IDs were kept).
    let chosen = list.iter().find(|d| match &settings.device {
        Some(wanted) => &d.id == wanted || &d.name == wanted,
        None => d.is_default,
    });
    if let Some(d) = chosen {
        if let Some((rate, channels, format)) = &d.default_config {
            ui.label(format!(
                "Default: {rate} Hz, {}, {format}",
                words::count(usize::from(*channels), "channel", "channels")
            ));
        }
        let mut rates: Vec<String> =
            d.sample_rates.iter().map(|(a, b)| if a == b { format!("{a}") } else { format!("{a}–{b}") }).collect();
        rates.dedup();
        let channels: Vec<u32> = d.channels.iter().copied().map(u32::from).collect();
        ui.label(format!("Rates: {} Hz; channels {}", rates.join(", "), devices::runs(&channels)));
    }
    let supported = |rate: u32| chosen.is_none_or(|d| d.sample_rates.iter().any(|&(a, b)| (a..=b).contains(&rate)));
    let rate_text = settings.sample_rate_hz.map_or_else(|| "device default".to_owned(), |r| format!("{r} Hz"));
    egui::ComboBox::from_label("Sample rate").selected_text(rate_text).show_ui(ui, |ui| {
        ui.selectable_value(&mut settings.sample_rate_hz, None, "device default");
        for rate in COMMON_RATES_HZ.into_iter().filter(|&r| supported(r)) {
            ui.selectable_value(&mut settings.sample_rate_hz, Some(rate), format!("{rate} Hz"));
        }
    });
    let max_channel = chosen.and_then(|d| d.channels.iter().max()).map_or(31, |&c| usize::from(c.max(1)) - 1);
    ui.horizontal(|ui| {
        let label = ui.label("Channel (from 0)");
        ui.add(egui::DragValue::new(&mut settings.channel).range(0..=max_channel)).labelled_by(label.id);
    });
    if (settings.device.clone(), settings.sample_rate_hz, settings.channel) != before {
        command = Some(SessionCommand::Restart);
    }
    command
}

/// The device list, grouped (system and servers, sound cards, plugins), each by its plain name with the raw
/// one in its tooltip; a choice is kept by the device's ID, which is unique where names repeat.
fn device_combo_ui(ui: &mut egui::Ui, settings: &mut Settings, list: &[DeviceInfo]) {
    let named: Vec<(&DeviceInfo, String, Group)> = list
        .iter()
        .map(|d| {
            let (plain, group) = devices::plain_name(&d.id, &d.name);
            (d, if d.is_default { format!("{plain} (default)") } else { plain }, group)
        })
        .collect();
    let current = match &settings.device {
        None => "Default input".to_owned(),
        Some(wanted) => named
            .iter()
            .find(|(d, _, _)| &d.id == wanted || &d.name == wanted)
            .map_or_else(|| wanted.clone(), |(_, plain, _)| plain.clone()),
    };
    let combo = egui::ComboBox::from_label("Device").selected_text(current).width(220.0);
    combo.show_ui(ui, |ui| {
        ui.selectable_value(&mut settings.device, None, "Default input");
        for group in Group::ALL {
            let mut members = named.iter().filter(|(_, _, g)| *g == group).peekable();
            if members.peek().is_none() {
                continue;
            }
            ui.separator();
            ui.weak(group.heading());
            for (d, plain, _) in members {
                ui.selectable_value(&mut settings.device, Some(d.id.clone()), plain)
                    .on_hover_text(format!("{}\n{}", d.name, d.id));
            }
        }
    });
}

fn simulated_ui(ui: &mut egui::Ui, settings: &mut Settings) -> Option<SessionCommand> {
    let sim = &mut settings.sim;
    let mut changed = false;
    let mut restart = false;
    ui.label("Beacon IDs, nearest first:");
    let ids = ui.add(egui::TextEdit::singleline(&mut sim.ids).hint_text("0x1234, 0x0042"));
    if ids.lost_focus() {
        restart = true;
    }
    if let Err(e) = sim.parse_ids() {
        ui.colored_label(Palette::of(ui).warning, e);
    }
    changed |= ui
        .add(egui::Slider::new(&mut sim.distance_m, 0.3..=10.0).logarithmic(true).suffix(" m").text("distance"))
        .changed();
    changed |= ui.add(egui::Slider::new(&mut sim.noise_dbfs, -90.0..=-20.0).suffix(" dBFS").text("noise")).changed();
    restart |= ui
        .add(egui::Slider::new(&mut sim.clock_ppm, -30_000.0..=30_000.0).suffix(" ppm").text("clock error"))
        .drag_stopped();
    changed |= ui.checkbox(&mut sim.flicker, "Mains flicker of other lamps").changed();
    ui.add_enabled_ui(sim.flicker, |ui| {
        changed |=
            ui.add(egui::Slider::new(&mut sim.flicker_dbfs, -60.0..=-6.0).suffix(" dBFS").text("flicker")).changed();
        ui.horizontal(|ui| {
            changed |= ui.radio_value(&mut sim.flicker_hz, 100.0, "100 Hz").changed();
            changed |= ui.radio_value(&mut sim.flicker_hz, 120.0, "120 Hz").changed();
        });
    });
    ui.horizontal(|ui| {
        ui.label("Sample rate");
        restart |= ui.radio_value(&mut sim.sample_rate_hz, 44_100, "44.1 kHz").changed();
        restart |= ui.radio_value(&mut sim.sample_rate_hz, 48_000, "48 kHz").changed();
    });
    if restart {
        Some(SessionCommand::Restart)
    } else if changed {
        Some(SessionCommand::UpdateSimulation)
    } else {
        None
    }
}

fn decoder_ui(ui: &mut egui::Ui, settings: &mut Settings) -> Option<SessionCommand> {
    ui.heading("Decoder");
    let before = (settings.mode, settings.chip_rate_hz, settings.pattern_bits, settings.inverted);
    egui::ComboBox::from_label("Mode").selected_text(settings.mode.as_str()).show_ui(ui, |ui| {
        for mode in Mode::ALL {
            ui.selectable_value(&mut settings.mode, mode, mode.as_str());
        }
    });
    let mut rate_done = false;
    ui.add_enabled_ui(settings.mode != Mode::Tone, |ui| {
        ui.horizontal(|ui| {
            let label = ui.label("Chip rate");
            let (lo, hi) = CHIP_RATE_RANGE_HZ;
            let value = egui::DragValue::new(&mut settings.chip_rate_hz).range(lo..=hi).speed(10.0).suffix(" chips/s");
            let r = ui.add(value).labelled_by(label.id);
            rate_done = r.drag_stopped() || r.lost_focus();
        });
    });
    let more_done = ui.add_enabled_ui(settings.mode == Mode::Manchester, |ui| more_rates_ui(ui, settings)).inner;
    ui.add_enabled_ui(settings.mode == Mode::NrzPattern, |ui| {
        ui.horizontal(|ui| {
            let label = ui.label("Pattern bits");
            ui.add(egui::DragValue::new(&mut settings.pattern_bits).range(8..=64).speed(0.1)).labelled_by(label.id);
        });
        settings.pattern_bits = (settings.pattern_bits / 4 * 4).clamp(8, 64);
    });
    ui.checkbox(&mut settings.inverted, "Inverting amplifier (manchester finds out itself)");
    let after = (settings.mode, settings.chip_rate_hz, settings.pattern_bits, settings.inverted);
    // The chip rate restarts the capture once its drag or typing is done; the rest at once.
    let rate_changed = after.1 != before.1;
    (rate_done || more_done || (after != before && !rate_changed)).then_some(SessionCommand::Restart)
}

/// The other chip rates, typed as a list: taken when the field loses focus, refused (and said why) if one
/// is not a rate. Returns whether they changed.
fn more_rates_ui(ui: &mut egui::Ui, settings: &mut Settings) -> bool {
    let id = ui.make_persistent_id("more chip rates");
    let edit_id = id.with("edit");
    let written = |rates: &[f64]| rates.iter().map(|r| format!("{r}")).collect::<Vec<_>>().join(", ");
    // The text typed is kept while it is being typed or refused; otherwise the field shows the settings (which
    // the debugger's "Use them" may have changed).
    let focused = ui.memory(|m| m.has_focus(edit_id));
    let (mut text, mut error) = match ui.data_mut(|d| d.get_temp::<(String, Option<String>)>(id)) {
        Some((text, error)) if focused || error.is_some() => (text, error),
        _ => (written(&settings.more_chip_rates_hz), None),
    };
    let mut changed = false;
    ui.horizontal(|ui| {
        let label = ui.label("Also at");
        let edit = egui::TextEdit::singleline(&mut text).id(edit_id).hint_text("none").desired_width(110.0);
        let r = ui.add(edit).labelled_by(label.id).on_hover_text(
            "Chip rates of other Manchester beacons, chips/s, comma-separated, strongest first: each rate is \
             decoded from what the rates before leave once their beacons are cancelled",
        );
        if r.changed() {
            error = None;
        }
        if r.lost_focus() {
            match parse_rates(&text) {
                Ok(rates) => {
                    changed = rates != settings.more_chip_rates_hz;
                    settings.more_chip_rates_hz = rates;
                    text = written(&settings.more_chip_rates_hz);
                }
                Err(e) => error = Some(e),
            }
        }
    });
    if let Some(e) = &error {
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
    ui.data_mut(|d| d.insert_temp(id, (text, error)));
    changed
}

/// Chip rates separated by commas or spaces, each within the decoder's limits, at most three.
fn parse_rates(text: &str) -> Result<Vec<f64>, String> {
    let (lo, hi) = CHIP_RATE_LIMITS_HZ;
    let rates = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| match t.parse::<f64>() {
            Ok(r) if r.is_finite() && (lo..=hi).contains(&r) => Ok(r),
            _ => Err(format!("{t} is not a chip rate from {lo} to {hi}")),
        })
        .collect::<Result<Vec<f64>, String>>()?;
    if rates.len() >= MAX_CHIP_RATES {
        return Err(format!("at most {} more rates", MAX_CHIP_RATES - 1));
    }
    if let Some((a, b)) = lumisurvey_core::audio::close_chip_rates(&rates) {
        return Err(format!("{a} and {b} are one rate to the decoder"));
    }
    Ok(rates)
}

#[cfg(test)]
mod tests {
    #[test]
    fn other_rates_are_read_from_a_list_and_a_wrong_one_is_named() {
        assert_eq!(super::parse_rates("2000, 3000"), Ok(vec![2000.0, 3000.0]));
        assert_eq!(super::parse_rates(" 2000 3000,"), Ok(vec![2000.0, 3000.0]));
        assert_eq!(super::parse_rates(""), Ok(vec![]));
        assert_eq!(super::parse_rates("2000, fast"), Err("fast is not a chip rate from 100 to 100000".into()));
        assert_eq!(super::parse_rates("1e9"), Err("1e9 is not a chip rate from 100 to 100000".into()));
        assert_eq!(super::parse_rates("1000 2000 3000 5000"), Err("at most 3 more rates".into()));
        assert_eq!(super::parse_rates("2000, 2020"), Err("2000 and 2020 are one rate to the decoder".into()));
    }
}
