//! The bodies of the fuzz targets, one function of the raw input each. The same file is built by
//! `cargo fuzz` (each `fuzz_targets/NAME.rs` calls `NAME`) and, on stable, by the `fuzz_regressions` test of
//! lumisurvey-tests, which replays `fuzz/regressions/NAME/*` through [`ALL`]; so it uses only
//! lumisurvey-core and std.
//!
//! A target returns quietly on input the code refuses with an error, and panics (an `assert!`) when the code
//! panics or breaks a promise its docs make: a WAV read whole or a block at a time gives the same samples; a
//! loaded survey saves and loads back equal; a beacon ID prints as it parses; the streaming decoder gives the
//! same detections however its samples are chunked. Values with NaN are exempt from equality (NaN != NaN).

use std::io::Cursor;

use lumisurvey_core::audio::wav::{SampleFormat, WavReader, encode_wav, parse_wav};
use lumisurvey_core::audio::{
    ChipMark, DecoderConfig, Detection, MoreChipRates, PaperDecoder, RobustDecoder, ValidConfig, find_chip_rates,
    frame_marks, guess_chip_rate_hz, missed_manchester_frames, spectrum,
};
use lumisurvey_core::frame::{BeaconId, Mode, Pattern, beacon_chips, check_frame_word, frame_word};
use lumisurvey_core::survey::journal::{self as journal_file, Base};
use lumisurvey_core::survey::{self, Survey, csv};

/// A target's body: the raw input in, a panic if something is wrong.
pub type Target = fn(&[u8]);

/// Every target by name, as `fuzz/fuzz_targets/NAME.rs` and `fuzz/regressions/NAME/` name it.
pub const ALL: &[(&str, Target)] = &[
    ("wav", wav),
    ("survey_load", survey_load),
    ("survey_split", survey_split),
    ("survey_file", survey_file),
    ("csv_import", csv_import),
    ("decode", decode),
    ("beacon_id", beacon_id),
    ("journal", journal),
];

/// Samples the robust decoder reads from a parsed WAV file (the file's own sample rate, default mode).
const WAV_DECODE_SAMPLES: usize = 4096;
/// Captures shorter than this also go through the paper's decoder and the debugger's spectrum analyses.
const SMALL_CAPTURE_SAMPLES: usize = 50_000;

/// A WAV file read whole (`parse_wav`) and a block at a time (`WavReader::read_into`), channels 0 and 1:
/// the same outcome and the same samples. A file that reads also writes back as float and reads back the
/// same, and its first samples decode at the sample rate it declares.
pub fn wav(data: &[u8]) {
    for channel in [0, 1] {
        let whole = parse_wav(data, channel);
        let streamed = read_in_blocks(data, channel, [1, 3, 64, 1000, 65_536][data.len() % 5]);
        assert_eq!(whole.is_ok(), streamed.is_ok(), "channel {channel}: whole {whole:?}, in blocks {streamed:?}");
        let (Ok(audio), Ok(samples)) = (whole, streamed) else { continue };
        assert!(audio.samples == samples, "channel {channel}: the samples read in blocks differ");

        let Ok(bytes) = encode_wav(&audio.samples, audio.sample_rate_hz, SampleFormat::Float32) else { continue };
        let back = parse_wav(&bytes, 0);
        assert!(
            back.as_ref().is_ok_and(|b| b.samples == audio.samples && b.sample_rate_hz == audio.sample_rate_hz),
            "channel {channel}: written as float, it reads back as {:?}",
            back.map(|b| (b.sample_rate_hz, b.samples.len()))
        );

        let Ok(config) = DecoderConfig::new(f64::from(audio.sample_rate_hz)).check() else { continue };
        let head = &audio.samples[..audio.samples.len().min(WAV_DECODE_SAMPLES)];
        let _ = RobustDecoder::new(&config).decode(head);
    }
}

/// `WavReader::new` then `read_into` of at most `block` frames until it gives none.
fn read_in_blocks(data: &[u8], channel: usize, block: usize) -> Result<Vec<f32>, String> {
    let mut reader = WavReader::new(Cursor::new(data), channel, "<fuzz>").map_err(|e| e.to_string())?;
    let frames = reader.info().frames;
    let mut samples = Vec::new();
    while reader.read_into(&mut samples, block).map_err(|e| e.to_string())? > 0 {}
    assert_eq!(samples.len() as u64, frames, "the header's frame count");
    Ok(samples)
}

/// A survey's RON text loaded; a survey that loads saves (`to_ron`) and loads back equal.
pub fn survey_load(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(loaded) = survey::load_str(text, "<fuzz>") else { return };
    let saved = match survey::to_ron(&loaded) {
        Ok(saved) => saved,
        Err(e) => panic!("a survey that loaded does not save: {e}"),
    };
    let back = match survey::load_str(&saved, "<saved>") {
        Ok(back) => back,
        Err(e) => panic!("a saved survey does not load ({e}):\n{saved}"),
    };
    if !has_nan(&loaded) {
        assert!(back == loaded, "saved and loaded back, the survey differs:\n{saved}");
    }
}

/// The fingerprint list as `to_ron` writes it, which `load_str` reads line by line.
const LIST_OPEN: &str = "\n    fingerprints: [\n";

/// `load_str` reads a survey laid out as `to_ron` writes it line by line, and says it gives the same
/// survey as the plain RON parser: the same text with a comment line in the list (so not line by line)
/// must load the same, or fail as well.
pub fn survey_split(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Some(open) = text.find(LIST_OPEN) else { return };
    let body_start = open + LIST_OPEN.len();
    let plain_text = format!("{}        // not line by line\n{}", &text[..body_start], &text[body_start..]);
    let split = survey::load_str(text, "<fuzz>");
    let plain = survey::load_str(&plain_text, "<fuzz>");
    // Where the list opens inside a string, the comment went into the string: nothing to compare.
    let in_a_string = |s: &Survey| survey::to_ron(s).is_ok_and(|t| t.matches("fingerprints: [").count() > 1);
    if split.as_ref().is_ok_and(in_a_string) || plain.as_ref().is_ok_and(in_a_string) {
        return;
    }
    match (&split, &plain) {
        (Ok(a), Ok(b)) => assert!(has_nan(a) || a == b, "line by line and plain RON read different surveys"),
        (Err(_), Err(_)) => {}
        _ => panic!("line by line: {:?}\nplain RON: {:?}", split.map(|_| ()), plain.map(|_| ())),
    }
}

/// A survey file loaded from disk, as `load` streams it, and its text loaded in memory: the same survey,
/// or the same error; bytes that are not UTF-8 are an error from disk.
pub fn survey_file(data: &[u8]) {
    let path = std::env::temp_dir().join(format!("lumisurvey-fuzz-{}.ron", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let name = path.display().to_string();
    let from_disk = survey::load(&path);
    let _ = std::fs::remove_file(&path);
    let Ok(text) = std::str::from_utf8(data) else {
        assert!(from_disk.is_err(), "a file that is not UTF-8 loaded");
        return;
    };
    match (from_disk, survey::load_str(text, &name)) {
        (Ok(a), Ok(b)) => assert!(has_nan(&a) || a == b, "streamed from disk and loaded in memory, the surveys differ"),
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "streamed from disk and loaded in memory"),
        (a, b) => panic!("streamed from disk: {:?}\nin memory: {:?}", a.map(|_| ()), b.map(|_| ())),
    }
}

/// Wide CSV parsed and made a survey; that survey exported as CSV imports back to the same fingerprints.
pub fn csv_import(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(table) = csv::parse(text) else { return };
    let Ok(imported) = csv::to_survey(&table, "fuzz") else { return };
    let exported = csv::from_survey(&imported);
    let back = match csv::parse(&exported).and_then(|t| csv::to_survey(&t, "fuzz")) {
        Ok(back) => back,
        Err(e) => panic!("an imported survey's CSV does not import ({e}):\n{exported}"),
    };
    assert_eq!(back.fingerprints.len(), imported.fingerprints.len());
    for (a, b) in imported.fingerprints.iter().zip(&back.fingerprints) {
        let key = |f: &survey::Fingerprint| {
            let mut heard: Vec<(BeaconId, f64)> = f.heard.iter().map(|h| (h.id, h.mean_dbfs)).collect();
            heard.sort_by_key(|h| h.0);
            ((f.x_m, f.y_m, f.z_m), f.floor.clone(), heard)
        };
        assert_eq!(key(a), key(b), "exported as CSV and imported back:\n{exported}");
    }
}

/// Sample rates a sound card offers.
const SAMPLE_RATES_HZ: [f64; 12] = [
    8000.0, 11_025.0, 16_000.0, 22_050.0, 24_000.0, 32_000.0, 44_100.0, 48_000.0, 88_200.0, 96_000.0, 176_400.0,
    192_000.0,
];

/// Bytes of [`decode`]'s input that choose the configuration; the rest are samples.
const DECODE_HEADER: usize = 24;

/// The decoders on a configuration and samples from the input. Header (little-endian):
/// - byte 0: mode (`% 4`, 3 is `manchester` again; `manchester`, `nrz-pattern`, `tone`), bit 7 inverted,
///   bit 6 traced (`push_traced` and the debugger's frame marks), bit 5 the sample rate from bytes 8..16
///   (else from the table by byte 1), bit 4 the chip rate from bytes 16..24 (else the integer of bytes 2..4);
/// - byte 4: pattern bits, `8 + 4 (b % 15)`, or with bit 7 set `b & 0x7f` as given;
/// - bytes 5..8: chunk sizes `1 + b^2`, in turn; bytes 5 and 6 xor'ed, `% 10`, the beacons cancelled; byte 7's
///   bit 0, tones heard beside manchester; its bit 1, a second chip rate, `b / 2` of the first over 128.
///
/// The samples, `f32` each, go to the robust decoder in those chunks and, separately, all at once: the
/// same detections. A small capture also goes through the paper's decoder, the spectrum and the chip-rate
/// guess.
pub fn decode(data: &[u8]) {
    let Some((head, rest)) = data.split_first_chunk::<DECODE_HEADER>() else { return };
    let flags = head[0];
    let f64_at = |at: usize| f64::from_le_bytes([0, 1, 2, 3, 4, 5, 6, 7].map(|i| head[at + i]));
    let config = DecoderConfig {
        sample_rate_hz: if flags & 0x20 != 0 {
            f64_at(8)
        } else {
            SAMPLE_RATES_HZ[usize::from(head[1]) % SAMPLE_RATES_HZ.len()]
        },
        mode: [Mode::Manchester, Mode::NrzPattern, Mode::Tone, Mode::Manchester][usize::from(flags & 3)],
        chip_rate_hz: if flags & 0x10 != 0 { f64_at(16) } else { f64::from(u16::from_le_bytes([head[2], head[3]])) },
        pattern_bits: if head[4] & 0x80 != 0 { usize::from(head[4] & 0x7f) } else { 8 + 4 * usize::from(head[4] % 15) },
        inverted: flags & 0x80 != 0,
        // 9 is one more than the decoder takes.
        cancellations: usize::from(head[5] ^ head[6]) % 10,
        tones: head[7] & 1 != 0,
        more_chip_rates: MoreChipRates::default(),
    };
    let config = match head[7] & 2 != 0 {
        true => {
            let second = config.chip_rate_hz * f64::from(head[7] / 2) / 128.0;
            DecoderConfig { more_chip_rates: MoreChipRates::new(&[second]).unwrap_or_default(), ..config }
        }
        false => config,
    };
    let traced = flags & 0x40 != 0;
    let chunks = [head[5], head[6], head[7]].map(|b| 1 + usize::from(b) * usize::from(b));
    let samples: Vec<f32> = rest.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let Ok(valid) = config.check() else { return };

    let run = |sizes: &mut dyn Iterator<Item = usize>| {
        let mut decoder = RobustDecoder::new(&valid);
        let (mut detections, mut chips) = (Vec::new(), Vec::new());
        let mut from = 0;
        while from < samples.len() {
            let to = samples.len().min(from + sizes.next().unwrap_or(samples.len()));
            if traced {
                decoder.push_traced(&samples[from..to], &mut detections, &mut chips);
            } else {
                decoder.push(&samples[from..to], &mut detections);
            }
            from = to;
        }
        (decoder, detections, chips)
    };
    let (decoder, detections, chips) = run(&mut chunks.into_iter().cycle());
    let (_, whole, whole_chips) = run(&mut std::iter::empty());
    // Debug prints NaN as NaN: a comparison that NaN passes, and otherwise exact.
    assert_eq!(format!("{detections:?}"), format!("{whole:?}"), "detections, in chunks of {chunks:?} and whole");
    assert_eq!(format!("{chips:?}"), format!("{whole_chips:?}"), "chips, in chunks of {chunks:?} and whole");

    if traced {
        marks(&chips, &detections, &valid);
    }
    let _ = decoder.chip_rate_hz();
    let _ = decoder.report(samples.len(), detections);
    if samples.len() < SMALL_CAPTURE_SAMPLES {
        if let Ok(paper) = PaperDecoder::new(&valid) {
            let _ = paper.decode(&samples);
        }
        let _ = spectrum(&samples, config.sample_rate_hz);
        let _ = guess_chip_rate_hz(&samples, config.sample_rate_hz);
        let _ = find_chip_rates(&samples, config.sample_rate_hz, valid.get().cancellations, 2);
    }
}

/// The debugger's frames over the chips.
fn marks(chips: &[ChipMark], detections: &[Detection], valid: &ValidConfig) {
    let c = valid.get();
    let marks =
        frame_marks(chips, detections, c.sample_rate_hz, c.pattern_bits, valid.frame_duration_s() * c.sample_rate_hz);
    let _ = missed_manchester_frames(chips, &marks);
}

/// A written beacon ID parsed: it prints in a form that parses back to it, and its chips read back as it.
/// The bytes as chips (`b & 1`) make a pattern whose canonical rotation is canonical.
pub fn beacon_id(data: &[u8]) {
    if data.len() <= 64 {
        let chips: Vec<u8> = data.iter().map(|b| b & 1).collect();
        if let Ok(p) = Pattern::from_chips(&chips) {
            assert_eq!(Pattern::new(p.bits(), p.len()), Ok(p), "the canonical rotation of {chips:?}");
        }
    }
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(id) = text.parse::<BeaconId>() else { return };
    let written = id.to_string();
    assert_eq!(written.parse::<BeaconId>(), Ok(id), "{text:?} printed as {written:?}");
    match id {
        BeaconId::Manchester(n) => assert_eq!(check_frame_word(frame_word(n)), Some(n), "the frame word of {id}"),
        BeaconId::Pattern(p) => {
            let chips = beacon_chips(id).unwrap_or_default();
            assert_eq!(Pattern::from_chips(&chips), Ok(p), "the chips of {id}");
        }
        BeaconId::Tone(_) => assert_eq!(beacon_chips(id), None),
    }
}

/// A journal (`NAME.ron.journal`) read back and replayed onto an empty survey; each edit that applies is
/// undone by its inverse.
pub fn journal(data: &[u8]) {
    let path = std::env::temp_dir().join(format!("lumisurvey-fuzz-{}.ron.journal", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let recovered = journal_file::read(&path);
    let _ = std::fs::remove_file(&path);
    let Ok(recovered) = recovered else { return };
    let mut survey = match &recovered.base {
        Base::Untitled(s) => s.clone(),
        Base::File { .. } => Survey::new("fuzz"),
    };
    let _ = journal_file::replay(&recovered, Some(survey.clone()));
    for edit in &recovered.edits {
        let before = survey.clone();
        if edit.apply(&mut survey).is_err() {
            assert!(survey == before || has_nan(&before), "an edit that does not fit changed the survey");
            break;
        }
        let mut undone = survey.clone();
        if !has_nan(&survey) && !has_nan(&before) {
            assert!(edit.inverse().apply(&mut undone).is_ok() && undone == before, "the inverse of {:?}", edit.what);
        }
    }
}

/// A survey holding a NaN somewhere is the one kind not equal to itself.
#[allow(clippy::eq_op)]
fn has_nan(s: &Survey) -> bool {
    s != s
}
