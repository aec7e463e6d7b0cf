//! The camera decoder against the simulator's photos, fixed seeds, stated tolerances.

use crate::frame::{BeaconId, Mode};
use crate::sim::{Beacon, PhotoLamp, PhotoScene};

use super::*;

fn manchester(id: u16) -> Beacon {
    Beacon::new(BeaconId::Manchester(id))
}

fn config(row_time_s: f64) -> CameraConfig {
    CameraConfig { row_time_s: Some(row_time_s), ..CameraConfig::default() }
}

#[test]
fn a_lit_wall_decodes_to_its_id() {
    let scene = PhotoScene::new(640, 960, vec![PhotoLamp::wall(manchester(0x1234))], 1);
    let image = scene.render();
    let trace = decode(&image, &config(scene.row_time_s)).unwrap();
    let found: Vec<BeaconId> = trace.beacons().map(|(_, b)| b.id).collect();
    assert_eq!(
        found,
        vec![BeaconId::Manchester(0x1234)],
        "{:?}",
        trace.regions.iter().map(|r| &r.failure).collect::<Vec<_>>()
    );
    let region = trace.main_region().unwrap();
    assert_eq!(region.axis, StripeAxis::Rows);
    // 4000 chips/s at 20 us a row: 12.5 rows a chip, within the search's step.
    let width = region.stripe_width_rows().unwrap();
    assert!((width - 12.5).abs() < 0.1, "stripe width {width}");
}

#[test]
fn the_paper_decoder_reads_a_clean_wall() {
    // The paper reads a whole number of rows a chip: 4000 chips/s at 25 us a row is 10.
    let mut scene = PhotoScene::new(640, 960, vec![PhotoLamp::wall(manchester(0xbeef))], 2);
    scene.row_time_s = 25e-6;
    let image = scene.render();
    let trace = decode_paper(&image, &config(scene.row_time_s)).unwrap();
    let found: Vec<BeaconId> = trace.beacons().map(|(_, b)| b.id).collect();
    assert_eq!(found, vec![BeaconId::Manchester(0xbeef)]);
}

fn ids(trace: &PhotoTrace) -> Vec<BeaconId> {
    let mut found: Vec<BeaconId> = trace.beacons().map(|(_, b)| b.id).collect();
    found.sort();
    found
}

#[test]
fn a_portrait_photo_has_its_stripes_along_the_columns() {
    let mut scene = PhotoScene::new(960, 640, vec![PhotoLamp::wall(manchester(0x3c4d))], 3);
    scene.stripes = StripeAxis::Columns;
    let trace = decode(&scene.render(), &config(scene.row_time_s)).unwrap();
    assert_eq!(ids(&trace), vec![BeaconId::Manchester(0x3c4d)]);
    assert_eq!(trace.main_region().unwrap().axis, StripeAxis::Columns);
}

#[test]
fn three_lamps_in_one_photo_are_each_decoded() {
    // Discs of 400 rows at 30 us a row: 8.3 rows a chip, 48 chips across a disc's middle; 54 are needed, so
    // the lamps run at 8000 chips/s (4.2 rows a chip).
    let tones: Vec<PhotoLamp> = [0x1111u16, 0x2222, 0x3333]
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let mut b = manchester(id);
            b.chip_rate_hz = 8000.0;
            b.clock_ppm = [-12_000.0, 3_000.0, 15_000.0][k];
            PhotoLamp::disc(b, ((k as f64 + 0.5) / 3.0, 0.5), 200.0)
        })
        .collect();
    let mut scene = PhotoScene::new(1500, 560, tones, 4);
    scene.row_time_s = 30e-6;
    scene.exposure_s = 60e-6;
    let cfg = CameraConfig { chip_rate_hz: 8000.0, ..config(scene.row_time_s) };
    let trace = decode(&scene.render(), &cfg).unwrap();
    assert_eq!(
        ids(&trace),
        vec![BeaconId::Manchester(0x1111), BeaconId::Manchester(0x2222), BeaconId::Manchester(0x3333)]
    );
}

#[test]
fn tones_are_measured_within_half_a_percent_and_named_after_the_nearest() {
    let freqs = [2000u32, 3000, 4000];
    let lamps: Vec<PhotoLamp> = freqs
        .iter()
        .enumerate()
        .map(|(k, &f)| PhotoLamp::disc(Beacon::new(BeaconId::Tone(f)), ((k as f64 + 0.5) / 3.0, 0.5), 150.0))
        .collect();
    let mut scene = PhotoScene::new(1200, 400, lamps, 5);
    scene.row_time_s = 21.03e-6;
    let cfg = CameraConfig { mode: Mode::Tone, ..config(scene.row_time_s) };
    let trace = decode(&scene.render(), &cfg).unwrap();
    let mut measured: Vec<f64> = trace.beacons().filter_map(|(_, b)| b.frequency_hz).collect();
    measured.sort_by(f64::total_cmp);
    assert_eq!(measured.len(), 3, "{:?}", trace.regions.iter().map(|r| &r.failure).collect::<Vec<_>>());
    for (m, &f) in measured.iter().zip(&freqs) {
        assert!((m / f64::from(f) - 1.0).abs() < 0.005, "measured {m} Hz for {f} Hz");
    }
    let snapped = CameraConfig { tones_hz: vec![2000.0, 2500.0, 3000.0, 3500.0, 4000.0], ..cfg };
    let trace = decode(&scene.render(), &snapped).unwrap();
    assert_eq!(ids(&trace), vec![BeaconId::Tone(2000), BeaconId::Tone(3000), BeaconId::Tone(4000)]);
}

#[test]
fn without_a_row_time_the_stripes_tell_it() {
    let mut b = manchester(0x5a5a);
    b.clock_ppm = 0.0;
    let mut scene = PhotoScene::new(640, 1200, vec![PhotoLamp::wall(b)], 6);
    scene.row_time_s = 17.5e-6;
    let trace = decode(&scene.render(), &CameraConfig::default()).unwrap();
    assert_eq!(ids(&trace), vec![BeaconId::Manchester(0x5a5a)]);
    let estimate = trace.main_region().unwrap().row_time_estimate_s.unwrap();
    assert!((estimate / 17.5e-6 - 1.0).abs() < 0.01, "row time {} us", estimate * 1e6);
}

/// `simulate image`'s default photo (1920x1080, 20 us a row) with no row time given: the curve is levelled
/// over 24 chips of the width its stripes show, not an eighth of itself (over which a Manchester stream does
/// not balance, and the span read fell to 51 chips in two seeds of five).
#[test]
fn a_full_hd_wall_decodes_without_its_row_time_whatever_the_seed() {
    for seed in 1..=6 {
        let scene = PhotoScene::new(1920, 1080, vec![PhotoLamp::wall(manchester(0x1234))], seed);
        let trace = decode(&scene.render(), &CameraConfig::default()).unwrap();
        let region = trace.main_region().unwrap();
        assert_eq!(ids(&trace), vec![BeaconId::Manchester(0x1234)], "seed {seed}: {:?}", region.failure);
        let chips = region.stripes.as_ref().unwrap().chips.len();
        assert!(chips >= 80, "seed {seed}: {chips} chips of about 86");
    }
}

#[test]
fn patterns_pass_the_repetition_check() {
    let pattern: BeaconId = "p:0f3a9c55".parse().unwrap();
    let mut scene = PhotoScene::new(400, 1600, vec![PhotoLamp::wall(Beacon::new(pattern))], 7);
    scene.row_time_s = 10e-6;
    // 32 chips a period at 8000 chips/s and 10 us: 12.5 rows a chip, 3 periods in 1200 of its 1600 rows.
    let cfg = CameraConfig { mode: Mode::NrzPattern, chip_rate_hz: 8000.0, ..config(10e-6) };
    let mut b = Beacon::new(pattern);
    b.chip_rate_hz = 8000.0;
    scene.lamps = vec![PhotoLamp::wall(b)];
    let trace = decode(&scene.render(), &cfg).unwrap();
    assert_eq!(ids(&trace), vec![pattern]);
}

#[test]
fn jpeg_an_overlay_and_blur_do_not_stop_it() {
    let mut scene = PhotoScene::new(800, 1000, vec![PhotoLamp::wall(manchester(0x0bad))], 8);
    scene.jpeg_quality = Some(60);
    scene.overlay = true;
    scene.blur_px = 2.0;
    scene.noise = 4.0;
    let trace = decode(&scene.render(), &config(scene.row_time_s)).unwrap();
    assert_eq!(ids(&trace), vec![BeaconId::Manchester(0x0bad)]);
}

#[test]
fn photos_without_stripes_find_no_beacon_and_noise_never_names_one() {
    // A lamp that does not blink, a dark frame, and frames of noise of every kind: no ID.
    let mut steady = manchester(0x1234);
    steady.depth = 0.0;
    let scene = PhotoScene::new(640, 480, vec![PhotoLamp::wall(steady)], 9);
    assert!(decode(&scene.render(), &config(20e-6)).unwrap().beacons().next().is_none());
    let dark = PhotoScene::new(640, 480, Vec::new(), 10);
    assert!(decode(&dark.render(), &config(20e-6)).unwrap().beacons().next().is_none());
    let mut rng = crate::sim::Rng::new(11);
    for _ in 0..40 {
        let (w, h) = (64 + (rng.uniform() * 400.0) as u32, 64 + (rng.uniform() * 400.0) as u32);
        let scale = rng.range(1.0, 255.0);
        let pixels: Vec<u8> = (0..w * h).map(|_| (rng.uniform() * scale) as u8).collect();
        let image = image::GrayImage::from_raw(w, h, pixels).unwrap();
        for mode in [Mode::Manchester, Mode::NrzPattern] {
            let cfg = CameraConfig { mode, ..CameraConfig::default() };
            assert!(decode(&image, &cfg).unwrap().beacons().next().is_none());
            assert!(decode_paper(&image, &cfg).unwrap().beacons().next().is_none());
        }
    }
}

#[test]
fn bad_files_are_refused_with_a_reason() {
    use photo::decode_bytes;
    assert!(matches!(decode_bytes(b"", "x"), Err(CameraError::Empty { .. })));
    assert!(matches!(decode_bytes(b"not a picture at all", "x"), Err(CameraError::Format { .. })));
    // A PNG whose header claims 100000 x 100000 pixels is refused before any pixel is decoded.
    match decode_bytes(&png_claiming(100_000, 100_000), "huge.png") {
        Err(CameraError::TooLarge { width: 100_000, .. }) => {}
        other => panic!("expected a refusal for size, got {other:?}"),
    }
    // Truncated: a PNG is refused; a JPEG may decode with its missing part gray, but never panics.
    let scene = PhotoScene::new(64, 64, vec![PhotoLamp::wall(manchester(0x1234))], 12);
    let (mut png, mut jpeg) = (Vec::new(), Vec::new());
    scene.render().write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    scene.render().write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg).unwrap();
    for cut in [10, 40, png.len() / 2, png.len() - 20] {
        assert!(decode_bytes(&png[..cut], "cut.png").is_err(), "a PNG cut at {cut} bytes");
    }
    for cut in [10, 40, jpeg.len() / 2] {
        let _ = decode_bytes(&jpeg[..cut], "cut.jpg");
    }
    // One pixel and a 16-bit photo decode (to nothing, and to gray).
    let one = image::GrayImage::new(1, 1);
    let mut bytes = Vec::new();
    one.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).unwrap();
    let photo = decode_bytes(&bytes, "one.png").unwrap();
    assert!(decode(&photo.image, &CameraConfig::default()).unwrap().regions.is_empty());
    let deep =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(32, 32, |x, _| image::Luma([(x * 2000) as u16]));
    let mut bytes = Vec::new();
    image::DynamicImage::ImageLuma16(deep)
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    let photo = decode_bytes(&bytes, "deep.png").unwrap();
    assert_eq!(photo.image.get_pixel(31, 0).0[0], (62_000.0_f64 / 65535.0 * 255.0).round() as u8);
}

/// The bytes of a PNG whose header claims `width x height` gray pixels and which holds none.
fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        !bytes.iter().fold(!0u32, |c, &b| {
            (0..8).fold(c ^ u32::from(b), |c, _| if c & 1 != 0 { (c >> 1) ^ 0xedb8_8320 } else { c >> 1 })
        })
    }
    let mut chunk = b"IHDR".to_vec();
    chunk.extend_from_slice(&width.to_be_bytes());
    chunk.extend_from_slice(&height.to_be_bytes());
    chunk.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&chunk);
    png.extend_from_slice(&crc32(&chunk).to_be_bytes());
    for name in [b"IDAT", b"IEND"] {
        png.extend_from_slice(&[0, 0, 0, 0]);
        png.extend_from_slice(name);
        png.extend_from_slice(&crc32(name).to_be_bytes());
    }
    png
}

#[test]
fn a_photo_of_four_tone_lamps_places_the_camera() {
    // A camera facing the ceiling 2.2 m below it at (0.4, -0.3), its photo's top towards +y (so image x
    // is world x and image y is world y, facing up): where it sees each lamp follows.
    let (w, h, f) = (1600u32, 1200u32, 1400.0);
    let camera = [0.4, -0.3, 0.3];
    let lamps =
        [(2000u32, [-0.2, 0.2, 2.5]), (2500, [0.9, 0.1, 2.5]), (3000, [0.5, -0.8, 2.5]), (3500, [-0.1, -0.6, 2.5])];
    let discs: Vec<PhotoLamp> = lamps
        .iter()
        .map(|&(hz, p)| {
            let depth = p[2] - camera[2];
            let u = f64::from(w) / 2.0 + f * (p[0] - camera[0]) / depth;
            let v = f64::from(h) / 2.0 + f * (p[1] - camera[1]) / depth;
            PhotoLamp::disc(Beacon::new(BeaconId::Tone(hz)), (u / f64::from(w), v / f64::from(h)), 100.0)
        })
        .collect();
    let mut scene = PhotoScene::new(w, h, discs, 13);
    scene.row_time_s = 21e-6;
    scene.vignetting = 0.0;
    let image = scene.render();
    let cfg = CameraConfig { mode: Mode::Tone, tones_hz: vec![2000.0, 2500.0, 3000.0, 3500.0], ..config(21e-6) };
    let trace = decode(&image, &cfg).unwrap();
    let seen: Vec<pose::SeenLamp> = trace
        .beacons()
        .filter_map(|(region, beacon)| {
            let world = lamps.iter().find(|(hz, _)| BeaconId::Tone(*hz) == beacon.id)?.1;
            Some(pose::SeenLamp { world_m: world, pixel: pose::lamp_centre(&image, region.rect) })
        })
        .collect();
    assert_eq!(seen.len(), 4);
    let found = pose::solve(&seen, f, [f64::from(w) / 2.0, f64::from(h) / 2.0]).unwrap();
    let err = ((0..3).map(|k| (found.position_m[k] - camera[k]).powi(2)).sum::<f64>()).sqrt();
    // A pixel is 1.6 mm at 2.2 m through 1400 px, but lamps spanning a metre overhead leave a small shift
    // and a small tilt of the camera nearly alike (Luxapose reports decimetres): 5 cm.
    assert!(err < 0.05, "camera at {camera:?} placed at {:?}", found.position_m);
    assert!(found.tilt_deg < 2.0 && !found.mirrored, "tilt {}", found.tilt_deg);
}

#[test]
fn the_binary_image_drawn_small_shows_the_chips_under_each_pixel() {
    let scene = PhotoScene::new(640, 960, vec![PhotoLamp::wall(manchester(0x1234))], 1);
    let trace = decode(&scene.render(), &config(scene.row_time_s)).unwrap();
    let full = images::reconstructed(&trace);
    assert_eq!(full, images::reconstructed_at(&trace, 640, 960), "at full size the two agree");
    // A quarter of the size: each small pixel is the full image's pixel under its centre.
    let small = images::reconstructed_at(&trace, 160, 240);
    assert_eq!(small.dimensions(), (160, 240));
    let mismatched = (0..240u32)
        .flat_map(|y| (0..160u32).map(move |x| (x, y)))
        .filter(|&(x, y)| small.get_pixel(x, y) != full.get_pixel(4 * x + 2, 4 * y + 2))
        .count();
    assert_eq!(mismatched, 0);
    let white = small.pixels().filter(|p| p.0[0] == 255).count() as f64 / small.len() as f64;
    assert!((0.3..0.7).contains(&white), "Manchester chips are half bright: {white}");
    assert_eq!(images::reconstructed_at(&trace, 0, 5).len(), 0, "an empty size draws nothing");
}

#[test]
fn a_calibration_photo_of_a_known_tone_gives_the_row_time() {
    let mut scene = PhotoScene::new(1280, 720, vec![PhotoLamp::wall(Beacon::new(BeaconId::Tone(2500)))], 11);
    scene.row_time_s = 23.0e-6;
    let measured = profiles::calibrate_photo(&scene.render(), 2500.0).unwrap().expect("a tone's stripes");
    assert!((measured.row_time_s / 23.0e-6 - 1.0).abs() < 0.003, "{measured:?}");
    // Manchester stripes are no calibration: their widths are one to three chips, not one period.
    let scene = PhotoScene::new(1280, 720, vec![PhotoLamp::wall(manchester(0x1234))], 12);
    assert_eq!(profiles::calibrate_photo(&scene.render(), 2500.0).unwrap(), None);
}

/// Video frames, 30 a second, of a lamp too small for a frame: each reads about 25 chips, each starts 25.3
/// chips after the one before (1/30 s at 4000 chips/s is 133.3 chips, 25.3 past two frames of 54).
fn video_frames(id: u16, frames: usize, seed: u64) -> Vec<PhotoTrace> {
    video(id, frames, 30.0, 170.0, seed)
}

fn video(id: u16, frames: usize, fps: f64, radius_px: f64, seed: u64) -> Vec<PhotoTrace> {
    (0..frames)
        .map(|k| {
            let lamp = PhotoLamp::disc(manchester(id), (0.5, 0.5), radius_px);
            let mut scene = PhotoScene::new(640, 480, vec![lamp], seed + k as u64);
            scene.start_s = Some(0.002 + k as f64 / fps);
            decode(&scene.render(), &config(scene.row_time_s)).unwrap()
        })
        .collect()
}

#[test]
fn a_frame_no_photo_holds_is_assembled_from_video_frames() {
    let traces = video_frames(0x3c4d, 6, 40);
    assert!(traces.iter().all(|t| t.beacons().next().is_none()), "no one frame holds a whole frame");
    let chips: Vec<usize> = traces.iter().map(|t| t.regions[0].stripes.as_ref().map_or(0, |s| s.chips.len())).collect();
    assert!(chips.iter().all(|&n| (15..54).contains(&n)), "chips a photo: {chips:?}");
    let found = assemble(&traces);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].id, BeaconId::Manchester(0x3c4d));
    assert_eq!(found[0].chips, crate::frame::manchester_frame_chips(0x3c4d).to_vec());
    assert!(found[0].parts.len() >= 3);
    // Two frames do not cover the circle: nothing is named.
    assert!(assemble(&traces[..2]).is_empty());
    // Two frames each of two lamps at one place: neither lamp's frames cover its frame, so nothing.
    let mut mixed = video_frames(0x1111, 2, 50);
    mixed.extend(video_frames(0x2222, 2, 60));
    assert_eq!(assemble(&mixed), vec![]);
    // A photo that names another lamp at the place contradicts the assembly: nothing is named.
    let mut contradicted = traces.clone();
    let wall = PhotoScene::new(640, 960, vec![PhotoLamp::wall(manchester(0x0f0f))], 3);
    contradicted.push(decode(&wall.render(), &config(wall.row_time_s)).unwrap());
    assert_eq!(contradicted.last().unwrap().beacons().count(), 1);
    assert_eq!(assemble(&contradicted), vec![]);
}

/// Eight frames of videos of random IDs at four frame rates and three lamp sizes, fixed seeds: never a
/// wrong ID; named wherever the frames' windows can cover the 54 chips. At 25 fps a frame is 160 chips,
/// 2 short of three whole frames, so eight frames see one window slid by 14 chips: never enough. At 24
/// and 30 fps the smallest lamp's windows (about 16 chips) leave gaps between them.
#[test]
fn assembled_frames_are_never_wrong() {
    let mut rng = crate::sim::Rng::new(77);
    let (mut named, mut total) = (0usize, 0usize);
    for (k, fps) in [24.0, 25.0, 30.0, 60.0].into_iter().enumerate() {
        for (j, radius) in [130.0, 170.0, 200.0].into_iter().enumerate() {
            let id = (rng.next_u64() & 0xffff) as u16;
            let traces = video(id, 8, fps, radius, 100 + 10 * (3 * k + j) as u64);
            let found = assemble(&traces);
            for a in &found {
                assert_eq!(a.id, BeaconId::Manchester(id), "{fps} fps, radius {radius}: a wrong ID");
            }
            let coverable = fps == 60.0 || (fps != 25.0 && radius > 130.0);
            assert_eq!(found.len(), usize::from(coverable), "{fps} fps, radius {radius}");
            named += found.len();
            total += 1;
        }
    }
    assert_eq!((named, total), (7, 12));
}
