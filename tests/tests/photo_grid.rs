//! The share of simulated rolling-shutter photos decoded to the right ID, for the paper's decoder and the
//! production one, over a grid of exposure (1/16000 s up to the chip duration), row time (10 to 40 us), lens
//! blur, the lamp's falloff, sensor noise and JPEG quality. Each photo is a wall lit by a Manchester beacon
//! at 4000 chips/s with a random ID, clock error (within 2 %) and phase, 3024 rows tall as a 12-megapixel
//! phone photo is (800 columns of it: the stripes run across the width), with texture and vignetting.
//! A photo counts as decoded when the right ID is found and no other.
//!
//! The whole grid is heavy, so ignored by default: `make sweep` runs it in release and writes
//! `docs/photo_grid.{csv,txt}`. A corner of it runs with the tests.

use std::fmt::Write as _;

use lumisurvey_core::camera::{CameraConfig, decode, decode_paper};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::parallel;
use lumisurvey_core::sim::{Beacon, PhotoLamp, PhotoScene, Rng};
use lumisurvey_tests::workspace_root;

const CHIP_S: f64 = 1.0 / 4000.0;

#[derive(Debug, Clone, Copy)]
struct Cell {
    exposure_s: f64,
    row_time_s: f64,
    blur_px: f64,
    falloff: f64,
    noise: f64,
    jpeg: Option<u8>,
}

fn grid() -> Vec<Cell> {
    let mut cells = Vec::new();
    for exposure_s in [1.0 / 16_000.0, 125e-6, CHIP_S] {
        for row_time_s in [10e-6, 20e-6, 30e-6, 40e-6] {
            for blur_px in [0.5, 1.5, 3.0] {
                for falloff in [0.0, 0.5, 0.8] {
                    for noise in [2.0, 6.0] {
                        for jpeg in [None, Some(90), Some(60)] {
                            cells.push(Cell { exposure_s, row_time_s, blur_px, falloff, noise, jpeg });
                        }
                    }
                }
            }
        }
    }
    cells
}

/// Whether each decoder (production, paper) read the photo of `cell` drawn from `seed` right.
fn decode_cell(cell: &Cell, seed: u64) -> (bool, bool) {
    let mut rng = Rng::new(seed);
    let id = loop {
        let raw = (rng.uniform() * 65536.0) as u16;
        if let Ok(id) = BeaconId::manchester(raw) {
            break id;
        }
    };
    let mut beacon = Beacon::new(id);
    beacon.clock_ppm = rng.range(-20_000.0, 20_000.0);
    beacon.start_chip = rng.range(0.0, 54.0);
    let mut lamp = PhotoLamp::wall(beacon);
    lamp.falloff = cell.falloff;
    lamp.brightness = rng.range(120.0, 220.0);
    let mut scene = PhotoScene::new(800, 3024, vec![lamp], seed);
    scene.row_time_s = cell.row_time_s;
    scene.exposure_s = cell.exposure_s;
    scene.blur_px = cell.blur_px;
    scene.noise = cell.noise;
    scene.jpeg_quality = cell.jpeg;
    let image = scene.render();
    let config = CameraConfig {
        row_time_s: Some(cell.row_time_s),
        exposure_s: Some(cell.exposure_s),
        ..CameraConfig::default()
    };
    let right = |ids: Vec<BeaconId>| !ids.is_empty() && ids.iter().all(|&found| found == id);
    let robust = decode(&image, &config).map(|t| right(t.beacons().map(|(_, b)| b.id).collect())).unwrap_or(false);
    let paper = decode_paper(&image, &config).map(|t| right(t.beacons().map(|(_, b)| b.id).collect())).unwrap_or(false);
    (robust, paper)
}

/// Shares decoded right (production, paper) over `cells`, `seeds` photos a cell.
fn shares(cells: &[Cell], seeds: u64) -> Vec<(f64, f64)> {
    let jobs: Vec<(usize, u64)> = (0..cells.len()).flat_map(|c| (0..seeds).map(move |s| (c, s))).collect();
    let results = parallel::map(&jobs, |_, &(c, s)| decode_cell(&cells[c], 1000 * c as u64 + s + 1));
    let mut out = vec![(0.0, 0.0); cells.len()];
    for (&(c, _), &(robust, paper)) in jobs.iter().zip(&results) {
        out[c].0 += f64::from(u8::from(robust)) / seeds as f64;
        out[c].1 += f64::from(u8::from(paper)) / seeds as f64;
    }
    out
}

#[test]
fn a_corner_of_the_grid_decodes() {
    // The hardest row time with the longest exposure and the most blur, and the easiest: 4 photos each.
    let cells = [
        Cell { exposure_s: CHIP_S, row_time_s: 40e-6, blur_px: 3.0, falloff: 0.8, noise: 6.0, jpeg: Some(60) },
        Cell { exposure_s: 1.0 / 16_000.0, row_time_s: 10e-6, blur_px: 0.5, falloff: 0.0, noise: 2.0, jpeg: None },
    ];
    let got = shares(&cells, 4);
    for (cell, &(robust, _)) in cells.iter().zip(&got) {
        assert!(robust >= 0.75, "{cell:?}: production decoder read {robust} of its photos");
    }
}

#[test]
#[ignore = "the whole grid: make sweep"]
fn photo_grid() {
    let cells = grid();
    let seeds = 2;
    let got = shares(&cells, seeds);
    let mut csv = String::from("exposure_us,row_time_us,blur_px,falloff,noise,jpeg_quality,robust,paper\n");
    for (c, &(robust, paper)) in cells.iter().zip(&got) {
        let jpeg = c.jpeg.map(|q| q.to_string()).unwrap_or_default();
        let _ = writeln!(
            csv,
            "{:.1},{:.0},{},{},{},{jpeg},{robust:.2},{paper:.2}",
            c.exposure_s * 1e6,
            c.row_time_s * 1e6,
            c.blur_px,
            c.falloff,
            c.noise
        );
    }
    // The table: the share by each factor alone, over everything else.
    let mut txt = format!(
        "{} photos ({} cells x {seeds} seeds); share decoded to the right ID\n\n",
        cells.len() * seeds as usize,
        cells.len()
    );
    txt += "| factor | value | production | paper |\n| --- | --- | --- | --- |\n";
    type Key = fn(&Cell) -> String;
    let factors: [(&str, Key); 6] = [
        ("exposure", |c| format!("{:.1} us", c.exposure_s * 1e6)),
        ("row time", |c| format!("{:.0} us", c.row_time_s * 1e6)),
        ("blur", |c| format!("{} px", c.blur_px)),
        ("falloff", |c| format!("{}", c.falloff)),
        ("noise", |c| format!("{} gray levels", c.noise)),
        ("JPEG", |c| c.jpeg.map_or("lossless".to_owned(), |q| format!("quality {q}"))),
    ];
    for (name, key) in factors {
        let mut values: Vec<String> = Vec::new();
        for c in &cells {
            let k = key(c);
            if !values.contains(&k) {
                values.push(k);
            }
        }
        for v in values {
            let picked: Vec<&(f64, f64)> =
                cells.iter().zip(&got).filter(|(c, _)| key(c) == v).map(|(_, g)| g).collect();
            let n = picked.len() as f64;
            let robust = picked.iter().map(|g| g.0).sum::<f64>() / n;
            let paper = picked.iter().map(|g| g.1).sum::<f64>() / n;
            let _ = writeln!(txt, "| {name} | {v} | {:.1} % | {:.1} % |", 100.0 * robust, 100.0 * paper);
        }
    }
    let n = got.len() as f64;
    let robust = got.iter().map(|g| g.0).sum::<f64>() / n;
    let paper = got.iter().map(|g| g.1).sum::<f64>() / n;
    let _ = writeln!(txt, "| all | | **{:.1} %** | {:.1} % |", 100.0 * robust, 100.0 * paper);
    let docs = workspace_root().join("docs");
    std::fs::write(docs.join("photo_grid.csv"), csv).expect("docs/photo_grid.csv");
    std::fs::write(docs.join("photo_grid.txt"), &txt).expect("docs/photo_grid.txt");
    println!("{txt}");
    assert!(robust >= 0.95, "the production decoder read {:.1} % of the grid", 100.0 * robust);
}
