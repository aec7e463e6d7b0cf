//! The Photos view (F7): rolling-shutter photos through the camera decoder (`core::camera`, the paper's
//! Section V and Table I), every step drawn. A photo is opened from a file or dropped on the window; beside
//! it, the lit regions found, each named or told why not; the intermediates of Table I side by side
//! (blurred, normalized, the binary image rebuilt from the chips); the chosen region's curve with its
//! envelopes `L_max`, `L_min` and the threshold `L_thr`, which the alpha slider moves at once while the
//! photo is decoded again off the UI thread; and its chips, the frame's sync, ID and CRC marked. A folder
//! (or several photos dropped at once) fills a table, decoded one photo after another by a job.
//!
//! The photo is shown no larger than the GPU's texture limit (and 4096 pixels a side), the
//! intermediates at preview size; the decoder itself always reads the whole photo.

mod panel;
mod plots;
#[cfg(test)]
mod tests;
mod work;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use egui::{Key, TextureHandle, TextureOptions};
use lumisurvey_core::camera::{CameraConfig, DEFAULT_ALPHA, Decoder};
use lumisurvey_core::frame::{DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};

use crate::gui::actions::{Spec, plain};
use crate::gui::context::Context;
use crate::gui::dialog::FileDialog;
use crate::gui::jobs::Latest;
use crate::gui::views::View;
use work::{Decoded, Previews, Row};

/// The extensions the view opens.
pub const PHOTO_EXTENSIONS: &str = "png,jpg,jpeg";

/// What the Photos view is asked to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum PhotoCommand {
    ChooseFile,
    ChooseFolder,
    /// Show this photo through every step.
    Open(PathBuf),
    /// Fill the table with these photos, and show the first.
    OpenMany(Vec<PathBuf>),
    /// Fill the table with the folder's photos.
    OpenFolder(PathBuf),
    CancelTable,
    /// Draw this region's curve and chips.
    Select(usize),
    /// Decode with these settings.
    Set(PhotoSettings),
}

/// The Photos view's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PhotoAction {
    Open,
    OpenFolder,
}

impl PhotoAction {
    pub const ALL: &[Self] = &[Self::Open, Self::OpenFolder];

    pub fn spec(self) -> Spec {
        match self {
            Self::Open => {
                Spec::new("Open a photo...", "decode a rolling-shutter photo (PNG, JPEG)", PhotoCommand::ChooseFile)
                    .keys(const { &[plain(Key::O)] })
            }
            Self::OpenFolder => Spec::new(
                "Open a folder of photos...",
                "decode every photo of a folder into a table",
                PhotoCommand::ChooseFolder,
            ),
        }
    }
}

/// How photos are decoded: the camera decoder's settings as the panel edits them.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoSettings {
    pub mode: Mode,
    pub chip_rate_hz: f64,
    /// `None`: from a camera profile, else estimated from the stripes.
    pub row_time_us: Option<f64>,
    /// The tone beacons there are (mode `tone`).
    pub tones_hz: Vec<f64>,
    pub pattern_bits: usize,
    pub alpha: f64,
    pub decoder: Decoder,
}

impl Default for PhotoSettings {
    fn default() -> Self {
        Self {
            mode: Mode::Manchester,
            chip_rate_hz: DEFAULT_CHIP_RATE_HZ,
            row_time_us: None,
            tones_hz: Vec::new(),
            pattern_bits: DEFAULT_PATTERN_BITS,
            alpha: DEFAULT_ALPHA,
            decoder: Decoder::Robust,
        }
    }
}

impl PhotoSettings {
    pub fn config(&self) -> CameraConfig {
        CameraConfig {
            mode: self.mode,
            chip_rate_hz: self.chip_rate_hz,
            row_time_s: self.row_time_us.map(|us| us * 1e-6),
            exposure_s: None,
            alpha: self.alpha,
            tones_hz: self.tones_hz.clone(),
            pattern_bits: self.pattern_bits,
        }
    }
}

/// A decode asked for: the photo, which opening of it (opened again, a photo is read again), and the
/// settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeKey {
    pub path: PathBuf,
    pub opened: u64,
    pub settings: PhotoSettings,
}

impl DecodeKey {
    /// Whether `other` is of the same photo as read (only the settings differ).
    fn same_photo(&self, other: &Self) -> bool {
        self.path == other.path && self.opened == other.opened
    }
}

/// The view's state.
#[derive(Debug, Default)]
pub struct PhotoView {
    settings: PhotoSettings,
    /// The photo asked for, and the decode of it in flight.
    path: Option<PathBuf>,
    decoding: Latest<DecodeKey, Result<Decoded, String>>,
    /// The photo shown: its last decode.
    shown: Option<Decoded>,
    textures: Option<Textures>,
    /// The region whose curve and chips are drawn.
    region: usize,
    problem: Option<String>,
    table: Table,
    /// The tones as typed in the panel.
    tones_text: String,
    /// Photos opened so far: each opening's number.
    openings: u64,
    /// The decode wanted last frame: one is started only once what is wanted holds still for a frame, so
    /// that dragging the alpha slider does not start a decode a frame.
    last_wanted: Option<DecodeKey>,
    /// The user's cameras file; `None`: the data folder's ([`crate::cameras::default_path`]). Tests give
    /// their own, so that no user's calibration changes what they see.
    cameras_path: Option<PathBuf>,
}

/// A folder's (or a drop's) photos, decoded one after another.
#[derive(Debug, Default)]
struct Table {
    /// What the table lists: the folder's name, or how many photos were dropped.
    title: String,
    files: Vec<PathBuf>,
    rows: Arc<Mutex<Vec<Row>>>,
    job: Latest<(Vec<PathBuf>, PhotoSettings), ()>,
}

/// The shown photo's textures: the photo, the blurred and normalized previews, the binary image.
struct Textures {
    /// The decode they were made from (the binary image follows every decode).
    key: DecodeKey,
    photo: TextureHandle,
    blurred: TextureHandle,
    normalized: TextureHandle,
    binary: TextureHandle,
    /// The chosen region enlarged, and which region it is.
    crop: Option<(usize, TextureHandle)>,
}

impl std::fmt::Debug for Textures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Textures").field("key", &self.key).finish_non_exhaustive()
    }
}

impl PhotoView {
    pub fn apply(&mut self, command: PhotoCommand, cx: &mut Context<'_>) {
        match command {
            PhotoCommand::ChooseFile => {
                let start = self.path.clone();
                cx.out.choose(FileDialog::open_file("Open a photo", start, PHOTO_EXTENSIONS, |path| {
                    PhotoCommand::Open(path).into()
                }));
            }
            PhotoCommand::ChooseFolder => {
                let start = self.path.clone();
                let dialog =
                    FileDialog::folder("Open a folder of photos", start, |path| PhotoCommand::OpenFolder(path).into());
                cx.out.choose(dialog.without_new_folder());
            }
            PhotoCommand::Open(path) => self.open(path),
            PhotoCommand::OpenMany(paths) => {
                if let Some(first) = paths.first() {
                    self.open(first.clone());
                }
                self.table.title = crate::words::count(paths.len(), "photo dropped", "photos dropped");
                self.start_table(paths, cx);
            }
            PhotoCommand::OpenFolder(folder) => match work::list_photos(&folder) {
                Ok(paths) if paths.is_empty() => cx.out.warn(format!("no PNG or JPEG photo in {}", folder.display())),
                Ok(paths) => {
                    self.table.title = folder.display().to_string();
                    self.start_table(paths, cx);
                }
                Err(e) => cx.out.warn(e),
            },
            PhotoCommand::CancelTable => {
                self.table.job.cancel();
                cx.out.say("the table's decoding stopped");
            }
            PhotoCommand::Select(region) => self.region = region,
            PhotoCommand::Set(settings) => {
                if settings.alpha != self.settings.alpha {
                    self.move_threshold(settings.alpha);
                }
                self.settings = settings;
            }
        }
    }

    fn open(&mut self, path: PathBuf) {
        // Asked again, a photo is read again (it may have changed, or failed before).
        self.decoding.cancel();
        self.openings += 1;
        self.path = Some(path);
        self.region = 0;
        self.problem = None;
    }

    fn start_table(&mut self, files: Vec<PathBuf>, cx: &Context<'_>) {
        self.table.files.clone_from(&files);
        self.table.rows = Arc::new(Mutex::new(Vec::with_capacity(files.len())));
        let (rows, settings) = (Arc::clone(&self.table.rows), self.settings.clone());
        let key = (files.clone(), settings.clone());
        let cameras = self.cameras_path();
        self.table
            .job
            .start(cx.jobs, "photo table", key, move |cancel| work::table(&files, &settings, &cameras, &rows, cancel));
    }

    /// The threshold of the shown curves moves with the slider at once; the decode with it follows.
    fn move_threshold(&mut self, alpha: f64) {
        if let Some(shown) = &mut self.shown {
            for region in &mut shown.decode.trace.regions {
                region.curve.set_alpha(alpha as f32);
            }
        }
    }

    fn cameras_path(&self) -> PathBuf {
        self.cameras_path.clone().unwrap_or_else(crate::cameras::default_path)
    }

    /// The decode the view wants now, if any.
    fn wanted(&self) -> Option<DecodeKey> {
        Some(DecodeKey { path: self.path.clone()?, opened: self.openings, settings: self.settings.clone() })
    }

    /// Starts the decode asked for when it changed; takes a finished one, and makes its textures where
    /// there is a context to upload them to.
    fn take_jobs(&mut self, ctx: Option<&egui::Context>, cx: &Context<'_>) {
        // The table's rows arrive as they are done; its end only says it is over.
        if let Some(key) = self.table.job.asked().cloned() {
            let _ = self.table.job.take(&key);
        }
        let Some(key) = self.wanted() else { return };
        let have = self.shown.as_ref().is_some_and(|s| s.key == key);
        let still = self.last_wanted.as_ref() == Some(&key);
        if ctx.is_some() {
            self.last_wanted = Some(key.clone());
        }
        // Started while drawing, where the GPU's texture limit is known, once the settings hold still.
        if let Some(ctx) = ctx
            && !have
            && self.decoding.wants(&key)
        {
            if !still {
                ctx.request_repaint();
                return;
            }
            // The same photo again (another alpha, another mode): its pixels and previews are kept.
            let photo = self.shown.as_ref().filter(|s| s.key.same_photo(&key)).map(|s| Arc::clone(&s.photo));
            let max_side = ctx.input(|i| i.max_texture_side);
            let (job_key, cameras) = (key.clone(), self.cameras_path());
            self.decoding.start(cx.jobs, "photo decode", key.clone(), move |cancel| {
                Some(work::decode(job_key, photo, max_side, &cameras, cancel))
            });
        }
        match self.decoding.take(&key) {
            Some(Ok(mut done)) => {
                if done.previews.is_none() {
                    done.previews = self.shown.take().and_then(|s| s.previews);
                }
                if self.region >= done.decode.trace.regions.len() {
                    self.region = 0;
                }
                self.problem = None;
                self.shown = Some(done);
            }
            Some(Err(e)) => {
                self.problem = Some(e);
                self.shown = None;
                self.textures = None;
            }
            None => {}
        }
        if let (Some(ctx), Some(shown)) = (ctx, &self.shown) {
            if self.textures.as_ref().is_none_or(|t| t.key != shown.key) {
                self.textures = textures(ctx, shown, self.textures.take());
            }
            if let Some(t) = &mut self.textures
                && t.crop.as_ref().is_none_or(|(i, _)| *i != self.region)
            {
                let crop = shown.crops.get(self.region).cloned();
                t.crop = crop.map(|c| (self.region, ctx.load_texture("photo region", c, TextureOptions::NEAREST)));
            }
        }
    }

    /// Whether a photo is asked for (shown or being read).
    pub fn has_photo(&self) -> bool {
        self.path.is_some()
    }

    /// The decode in flight, or the table's.
    pub fn is_busy(&self) -> bool {
        self.decoding.is_running() || self.table.job.is_running()
    }
}

/// Uploads a decode's images: the photo and its previews only when they are new (another photo), the
/// binary image always.
fn textures(ctx: &egui::Context, shown: &Decoded, old: Option<Textures>) -> Option<Textures> {
    let binary = ctx.load_texture("photo binary", shown.binary.clone(), TextureOptions::NEAREST);
    let previews: &Previews = shown.previews.as_ref()?;
    let old = old.filter(|t| t.key.same_photo(&shown.key));
    let (photo, blurred, normalized) = match old {
        Some(t) => (t.photo, t.blurred, t.normalized),
        None => (
            ctx.load_texture("photo", previews.photo.clone(), TextureOptions::LINEAR),
            ctx.load_texture("photo blurred", previews.blurred.clone(), TextureOptions::LINEAR),
            ctx.load_texture("photo normalized", previews.normalized.clone(), TextureOptions::LINEAR),
        ),
    };
    Some(Textures { key: shown.key.clone(), photo, blurred, normalized, binary, crop: None })
}

impl View for PhotoView {
    fn logic(&mut self, cx: &mut Context<'_>) {
        self.take_jobs(None, cx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        self.take_jobs(Some(ui.ctx()), cx);
        egui::Panel::right("photos").resizable(true).default_size(290.0).size_range(240.0..=420.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panel::ui(ui, self, cx));
        });
        egui::CentralPanel::default().show(ui, |ui| plots::ui(ui, self, cx));
        if self.is_busy() {
            ui.ctx().request_repaint_after(std::time::Duration::from_millis(100));
        }
    }
}
