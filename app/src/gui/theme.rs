//! Every colour the window draws with, in one place, for the dark and the light theme.

use egui::Color32;
use serde::{Deserialize, Serialize};

/// The theme the user chose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Theme {
    #[default]
    Dark,
    Light,
    /// Follow the desktop.
    System,
}

impl Theme {
    pub const ALL: [Self; 3] = [Self::Dark, Self::Light, Self::System];

    pub fn label(self) -> &'static str {
        match self {
            Self::Dark => "Dark",
            Self::Light => "Light",
            Self::System => "System",
        }
    }

    pub fn apply(self, ctx: &egui::Context) {
        ctx.set_theme(match self {
            Self::Dark => egui::ThemePreference::Dark,
            Self::Light => egui::ThemePreference::Light,
            Self::System => egui::ThemePreference::System,
        });
    }
}

/// The colours of the plots and indicators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Palette {
    pub waveform: Color32,
    pub decision: Color32,
    pub chip_edge: Color32,
    pub frame_ok: Color32,
    pub frame_bad: Color32,
    pub cursor_a: Color32,
    pub cursor_b: Color32,
    pub meter: Color32,
    pub meter_hot: Color32,
    pub clip: Color32,
    pub warning: Color32,
    pub dim: Color32,
    /// The survey plan: fingerprints, the selected one, beacons, the spot being tagged.
    pub fingerprint: Color32,
    pub selected: Color32,
    pub beacon: Color32,
    pub tag_spot: Color32,
    /// The Localize view: the estimate with its trail and circle, and the truth (a simulated walk's, or
    /// clicked).
    pub estimate: Color32,
    pub truth: Color32,
}

impl Palette {
    pub fn of(ui: &egui::Ui) -> Self {
        if ui.visuals().dark_mode { Self::DARK } else { Self::LIGHT }
    }

    const DARK: Self = Self {
        waveform: Color32::from_rgb(110, 180, 255),
        decision: Color32::from_rgb(255, 200, 60),
        chip_edge: Color32::from_rgba_premultiplied(90, 90, 90, 90),
        frame_ok: Color32::from_rgb(70, 190, 90),
        frame_bad: Color32::from_rgb(230, 70, 60),
        cursor_a: Color32::from_rgb(240, 120, 240),
        cursor_b: Color32::from_rgb(80, 230, 230),
        meter: Color32::from_rgb(70, 190, 90),
        meter_hot: Color32::from_rgb(240, 180, 40),
        clip: Color32::from_rgb(240, 50, 40),
        warning: Color32::from_rgb(250, 170, 60),
        dim: Color32::from_gray(140),
        fingerprint: Color32::from_rgb(235, 235, 235),
        selected: Color32::from_rgb(255, 90, 200),
        beacon: Color32::from_rgb(255, 210, 60),
        tag_spot: Color32::from_rgb(80, 230, 230),
        estimate: Color32::from_rgb(255, 90, 200),
        truth: Color32::from_rgb(90, 230, 110),
    };

    const LIGHT: Self = Self {
        waveform: Color32::from_rgb(20, 90, 200),
        decision: Color32::from_rgb(190, 120, 0),
        chip_edge: Color32::from_gray(120),
        frame_ok: Color32::from_rgb(30, 140, 50),
        frame_bad: Color32::from_rgb(200, 40, 30),
        cursor_a: Color32::from_rgb(170, 40, 170),
        cursor_b: Color32::from_rgb(0, 140, 140),
        // Light enough that the bar's dark text reads on it.
        meter: Color32::from_rgb(130, 210, 140),
        meter_hot: Color32::from_rgb(245, 190, 90),
        clip: Color32::from_rgb(210, 30, 20),
        warning: Color32::from_rgb(190, 100, 0),
        dim: Color32::from_gray(110),
        fingerprint: Color32::from_rgb(30, 30, 30),
        selected: Color32::from_rgb(200, 0, 140),
        beacon: Color32::from_rgb(200, 120, 0),
        tag_spot: Color32::from_rgb(0, 140, 140),
        estimate: Color32::from_rgb(200, 0, 140),
        truth: Color32::from_rgb(20, 140, 40),
    };
}

/// The heatmap's colour for `t` in 0 (weak) to 1 (strong): a viridis-like ramp, readable on a plan in both
/// themes and by the colour-blind.
pub fn heat(t: f32) -> Color32 {
    const STOPS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let mix = |a: u8, b: u8| (f32::from(a) + (f32::from(b) - f32::from(a)) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    Color32::from_rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A heatmap's cell too far from any fingerprint to say anything: grey, half seen through.
pub const SPARSE: Color32 = Color32::from_rgba_unmultiplied_const(128, 128, 128, 150);
