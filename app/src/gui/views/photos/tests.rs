//! The Photos view alone, on the simulator's photos written to files: a photo decoded and drawn, the
//! alpha slider moving the threshold and decoding again, a region chosen, a folder's table with a broken
//! file in it, a photo wider than the texture limit shown downscaled, and an unreadable photo told.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::sim::{Beacon, PhotoLamp, PhotoScene};

use super::{PhotoCommand, PhotoSettings, PhotoView, plots};
use crate::gui::session::Session;
use crate::gui::settings::Settings;
use crate::gui::views::alone;

type Alone = alone::Alone<PhotoView>;

/// The view with a cameras file of its own that does not exist: the user's calibrations are not read.
fn harness() -> Harness<'static, Alone> {
    let cameras =
        std::env::temp_dir().join(format!("lumisurvey-photos-{}-none", std::process::id())).join("cameras.ron");
    let view = PhotoView { cameras_path: Some(cameras), ..PhotoView::default() };
    Alone::new(view, Session::default(), Settings::default()).harness([1200.0, 800.0])
}

/// The table's rows so far, and how many photos it lists.
fn table_rows(view: &PhotoView) -> (Vec<super::work::Row>, usize) {
    (view.table.rows.lock().unwrap().clone(), view.table.files.len())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumisurvey-photos-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A wall lit by `id`, `width x height`, 20 us a row, written as a PNG.
fn write_photo(path: &Path, id: u16, width: u32, height: u32, seed: u64) {
    let scene = PhotoScene::new(width, height, vec![PhotoLamp::wall(Beacon::new(BeaconId::Manchester(id)))], seed);
    scene.render().save(path).unwrap();
}

fn given_row_time() -> PhotoSettings {
    PhotoSettings { row_time_us: Some(20.0), ..PhotoSettings::default() }
}

#[test]
fn a_photo_is_decoded_and_every_step_drawn() {
    let dir = scratch("one");
    let path = dir.join("wall.png");
    write_photo(&path, 0x1234, 640, 960, 1);
    let mut h = harness();
    h.state_mut().apply(PhotoCommand::Set(given_row_time()));
    h.state_mut().apply(PhotoCommand::Open(path.clone()));
    h.run_steps(3);
    let shown = h.state().view.shown.as_ref().expect("decoded");
    let ids: Vec<BeaconId> = shown.decode.trace.beacons().map(|(_, b)| b.id).collect();
    assert_eq!(ids, vec![BeaconId::Manchester(0x1234)]);
    assert!(h.state().view.textures.is_some(), "the photo and its intermediates are textures");
    // The panel names the region and the row time; the middle draws the chips with the frame marked.
    h.get_by_label_contains("1: 0x1234");
    h.get_by_label_contains("row time 20.00 us (given)");
    h.get_by_label_contains("sync at chip");
    h.get_by_label_contains("CRC ok");
    h.get_by_label_contains("3b: normalized");
    // The binary preview is the chips: about half of the wall's pixels bright.
    let binary = &shown.binary;
    let bright = binary.pixels.iter().filter(|p| p.r() == 255).count() as f64 / binary.pixels.len() as f64;
    assert!((0.3..0.7).contains(&bright), "{bright}");

    // The slider's alpha moves the threshold at once, and the photo is decoded again with it.
    let before = h.state().view.shown.as_ref().unwrap().decode.trace.regions[0].curve.l_thr.clone();
    h.state_mut().apply(PhotoCommand::Set(PhotoSettings { alpha: 0.3, ..given_row_time() }));
    let moved = &h.state().view.shown.as_ref().unwrap().decode.trace.regions[0].curve;
    assert!((moved.alpha - 0.3).abs() < 1e-6 && moved.l_thr != before, "the threshold follows the slider at once");
    h.run_steps(3);
    let again = h.state().view.shown.as_ref().unwrap();
    assert!((again.key.settings.alpha - 0.3).abs() < 1e-9, "decoded again at the new alpha");
    assert!(again.previews.is_some(), "the previews are kept across a decode of the same photo");
    assert_eq!(again.decode.trace.beacons().count(), 1, "0.3 still reads the clean wall");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_broken_cameras_file_is_told_and_the_photo_still_decodes() {
    let dir = scratch("cameras");
    let path = dir.join("wall.png");
    write_photo(&path, 0x4321, 640, 960, 4);
    let cameras = dir.join("cameras.ron");
    std::fs::write(&cameras, b"(cameras: [oops").unwrap();
    let mut h = harness();
    h.state_mut().view.cameras_path = Some(cameras.clone());
    h.state_mut().apply(PhotoCommand::Set(given_row_time()));
    h.state_mut().apply(PhotoCommand::Open(path));
    h.run_steps(3);
    let shown = h.state().view.shown.as_ref().expect("decoded");
    let ids: Vec<BeaconId> = shown.decode.trace.beacons().map(|(_, b)| b.id).collect();
    assert_eq!(ids, vec![BeaconId::Manchester(0x4321)], "the built-in profiles and the given row time still serve");
    h.get_by_label_contains("is not a cameras file");
    assert_eq!(std::fs::read(&cameras).unwrap(), b"(cameras: [oops", "the broken file is left as it was");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_folder_fills_the_table_and_a_broken_file_is_told_not_fatal() {
    let dir = scratch("folder");
    write_photo(&dir.join("a.png"), 0x1111, 480, 720, 2);
    write_photo(&dir.join("b.png"), 0x2222, 480, 720, 3);
    std::fs::write(dir.join("c.jpg"), b"not a jpeg").unwrap();
    std::fs::write(dir.join("notes.txt"), b"skipped").unwrap();
    let mut h = harness();
    h.state_mut().apply(PhotoCommand::Set(given_row_time()));
    h.state_mut().apply(PhotoCommand::OpenFolder(dir.clone()));
    h.run_steps(3);
    let (rows, total) = table_rows(&h.state().view);
    assert_eq!(total, 3, "PNG and JPEG files only");
    let named: Vec<Vec<String>> =
        rows.iter().filter_map(|r| r.outcome.as_ref().ok()).map(|s| s.beacons.clone()).collect();
    assert_eq!(named, vec![vec!["0x1111".to_owned()], vec!["0x2222".to_owned()]]);
    assert!(rows[2].outcome.is_err());
    h.get_by_label_contains("2 of 3 photos name a beacon");
    h.get_by_label("unreadable");
    // A row clicked opens that photo.
    h.get_by_label("b.png").click();
    h.run_steps(4);
    let shown = h.state().view.shown.as_ref().expect("b.png shown");
    assert_eq!(shown.key.path, dir.join("b.png"));
    // The broken one opened alone is told in the panel, not a panic.
    h.state_mut().apply(PhotoCommand::Open(dir.join("c.jpg")));
    h.run_steps(3);
    assert!(h.state().view.shown.is_none());
    let problem = h.state().view.problem.clone().expect("a message");
    assert!(problem.contains("c.jpg"), "{problem}");
    // An empty folder is a warning, nothing more: the table stays as it was.
    let empty = scratch("empty");
    let a = h.state_mut();
    a.said.clear();
    a.apply(PhotoCommand::OpenFolder(empty.clone()));
    let notice = a.said.last().expect("a notice");
    assert!(notice.is_error && notice.text.contains("no PNG or JPEG photo"), "{notice:?}");
    assert_eq!(table_rows(&h.state().view).1, 3);
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(empty);
}

#[test]
fn a_photo_wider_than_the_texture_limit_is_shown_downscaled() {
    let dir = scratch("wide");
    let path = dir.join("wide.png");
    write_photo(&path, 0x3c4d, 5000, 400, 4);
    let mut h = harness();
    let limit = h.ctx.input(|i| i.max_texture_side);
    assert!(limit < 5000, "the harness's limit is {limit}");
    h.state_mut().apply(PhotoCommand::Set(given_row_time()));
    h.state_mut().apply(PhotoCommand::Open(path));
    h.run_steps(3);
    let shown = h.state().view.shown.as_ref().expect("decoded");
    let previews = shown.previews.as_ref().unwrap();
    let [w, ht] = previews.photo.size;
    assert!(w <= limit && w > limit / 2, "shown {w} wide under a limit of {limit}");
    assert!((w as f64 / ht as f64 - 12.5).abs() < 0.2, "its shape kept: {w} x {ht}");
    assert_eq!(shown.decode.trace.width, 5000, "the decoder read the whole photo");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn chips_fall_in_the_frames_fields() {
    use plots::Field;
    // FRAME.md: 6 chips of sync, 32 of the ID (16 bits, Manchester), 16 of the CRC; back to back.
    assert_eq!(plots::field(10, 10), Field::Sync);
    assert_eq!(plots::field(16, 10), Field::Id);
    assert_eq!(plots::field(48, 10), Field::Crc);
    assert_eq!(plots::field(63, 10), Field::Crc);
    assert_eq!(plots::field(64, 10), Field::Sync, "the next frame");
    assert_eq!(plots::field(9, 10), Field::Crc, "the frame before");
    assert_eq!(super::panel::parse_tones("2000, 3000 4000"), Ok(vec![2000.0, 3000.0, 4000.0]));
    assert!(super::panel::parse_tones("2000, 90000").is_err());
    assert!(super::panel::parse_tones("nan").is_err());
}

#[test]
fn a_long_table_lays_out_only_the_rows_in_sight() {
    let mut h = harness();
    let files: Vec<PathBuf> = (0..2000).map(|i| PathBuf::from(format!("/photos/p{i:04}.jpg"))).collect();
    let rows = files
        .iter()
        .map(|path| super::work::Row {
            path: path.clone(),
            outcome: Ok(super::work::Summary {
                width: 640,
                height: 480,
                beacons: vec!["0x1234".into()],
                row_time: None,
                millis: 1.0,
            }),
        })
        .collect();
    let view = &mut h.state_mut().view;
    view.table.title = "photos".into();
    view.table.files = files;
    *view.table.rows.lock().unwrap() = rows;
    h.run_steps(2);
    h.get_by_label_contains("2000 of 2000 photos name a beacon");
    h.get_by_label("p0000.jpg");
    assert!(h.query_by_label("p1999.jpg").is_none(), "a row far below the fold is not laid out");
}

#[test]
fn a_folder_lists_its_photo_files_and_links_to_them_by_name() {
    let dir = scratch("list");
    for name in ["a.png", "B.JPG", "notes.txt"] {
        std::fs::write(dir.join(name), b"x").unwrap();
    }
    std::fs::create_dir(dir.join("folder.png")).unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.join("a.png"), dir.join("link.png")).unwrap();
        std::os::unix::fs::symlink(dir.join("gone.png"), dir.join("dangling.png")).unwrap();
    }
    let names: Vec<String> = super::work::list_photos(&dir)
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let mut expected = vec!["B.JPG", "a.png"];
    if cfg!(unix) {
        expected.push("link.png");
    }
    assert_eq!(names, expected, "a folder named like a photo and a link to nothing are not photos");
    assert!(super::work::list_photos(&dir.join("missing")).unwrap_err().contains("cannot read the folder"));
    let _ = std::fs::remove_dir_all(dir);
}
