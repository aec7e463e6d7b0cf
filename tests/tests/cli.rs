//! The command line end to end: `simulate audio` writes a WAV, `decode-audio` reads it back, through the
//! built binary, and bad input is one line on stderr and a non-zero exit, never a panic.

use lumisurvey_core::audio::wav::wav_header;
use lumisurvey_tests::{run, scratch_dir};
use serde_json::Value;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn decode_json(path: &str, extra: &[&str]) -> Value {
    let mut args = vec!["decode-audio", path, "--json"];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(out.status.success(), "decode-audio failed: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn simulate_then_decode_every_mode() {
    let dir = scratch_dir("modes");
    for (mode, id, extra) in [
        ("manchester", "0xbeef", vec!["--sample-rate", "44100", "--clock-ppm", "-15000", "--hpf-hz", "30"]),
        ("nrz-pattern", "p:0f3a9c55", vec!["--clock-ppm", "8000"]),
        ("tone", "f:3000", vec!["--flicker-db", "10"]),
    ] {
        let wav = dir.join(format!("{mode}.wav"));
        let wav = wav.to_str().unwrap();
        let mut args =
            vec!["simulate", "audio", "-o", wav, "--mode", mode, "--id", id, "--seconds", "2", "--seed", "7"];
        args.extend(extra.iter().copied());
        let out = run(&args);
        assert!(out.status.success(), "simulate: {}", text(&out.stderr));
        let v = decode_json(wav, &["--mode", mode]);
        assert_eq!(v["mode"], mode);
        assert_eq!(v["decoder"], "robust");
        let beacons = v["beacons"].as_array().unwrap();
        assert_eq!(beacons.len(), 1, "{mode}: {beacons:?}");
        assert_eq!(beacons[0]["id"], id);
        // -20 dBFS swing by default: within 1 dB.
        let dbfs = beacons[0]["amplitude_dbfs"].as_f64().unwrap();
        assert!((dbfs + 20.0).abs() < 1.0, "{mode}: {dbfs} dBFS");
        assert!(beacons[0]["frames_ok"].as_u64().unwrap() > 20);
        for key in ["sample_rate_hz", "samples", "chip_rate_hz", "detections"] {
            assert!(v.get(key).is_some(), "{key} missing");
        }
        let d = &v["detections"][0];
        for key in ["t_s", "id", "crc_ok", "amplitude", "confidence"] {
            assert!(d.get(key).is_some(), "detection {key} missing");
        }
    }
    let manchester = decode_json(dir.join("manchester.wav").to_str().unwrap(), &[]);
    assert_eq!(manchester["sample_rate_hz"], 44_100.0);
    assert_eq!(manchester["samples"], 88_200);
    let rate = manchester["chip_rate_hz"].as_f64().unwrap();
    assert!((rate / 3940.0 - 1.0).abs() < 1e-3, "measured chip rate {rate}");
}

/// `simulate audio --id A,B --level-dbfs LA,LB --clock-ppm CA,CB`: both lamps summed in one file, each on
/// its own clock; the decoder of the first's mode reads the first at its level (and, with `--tones`, the
/// tone under it); a wrong list is one line.
#[test]
fn simulate_audio_sums_several_beacons() {
    let dir = scratch_dir("several");
    let wav = dir.join("two.wav");
    let wav = wav.to_str().unwrap();
    let args = ["simulate", "audio", "-o", wav, "--id", "0x1a2b,f:2500", "--level-dbfs", "-20,-26"];
    let out = run(&[&args[..], &["--clock-ppm", "300,-200", "--seconds", "2"]].concat());
    assert!(out.status.success(), "simulate: {}", text(&out.stderr));
    assert!(text(&out.stderr).contains("beacons 0x1a2b at -20 dBFS, f:2500 at -26 dBFS"), "{}", text(&out.stderr));
    let v = decode_json(wav, &[]);
    let beacons = v["beacons"].as_array().unwrap();
    assert_eq!(beacons.len(), 1, "{beacons:?}");
    assert_eq!(beacons[0]["id"], "0x1a2b");
    let dbfs = beacons[0]["amplitude_dbfs"].as_f64().unwrap();
    assert!((dbfs + 20.0).abs() < 1.0, "{dbfs} dBFS under a tone 6 dB below");
    // With --tones, the tone too, heard once the lamp is cancelled.
    let v = decode_json(wav, &["--tones"]);
    let ids: Vec<&str> = v["beacons"].as_array().unwrap().iter().map(|b| b["id"].as_str().unwrap()).collect();
    assert_eq!(ids.len(), 2, "{ids:?}");
    assert!(ids[0] == "0x1a2b" && ids[1].starts_with("f:25"), "{ids:?}");
    let many: Vec<String> = (1..=65).map(|k| format!("0x{k:04x}")).collect();
    let (many, levels) = (many.join(","), vec!["-40"; 65].join(","));
    let level_arg = format!("--level-dbfs={levels}");
    for (bad, says) in [
        (vec!["--id", many.as_str(), level_arg.as_str()], "names 65 beacons: at most 64"),
        (vec!["--id", "0x1a2b,0x3c4d"], "--level-dbfs gives 1 for 2 beacons"),
        (vec!["--id", "0x1a2b,0x1a2b", "--level-dbfs", "-20,-30"], "names 0x1a2b twice"),
        (vec!["--id", "0x1a2b,0x3c4d", "--level-dbfs", "-20,-30", "--clock-ppm", "1,2,3"], "3 clocks for 2 beacons"),
    ] {
        let out = run(&[&["simulate", "audio", "-o", wav][..], &bad].concat());
        assert!(!out.status.success() && text(&out.stderr).contains(says), "{bad:?}: {}", text(&out.stderr));
    }
}

/// Two Manchester lamps 10 dB apart on clocks 3 % apart: `decode-audio` hears both, the weaker once the
/// stronger is cancelled, each at its level; `--cancel 0` hears only the stronger; `--cancel 9` is refused.
#[test]
fn decode_audio_hears_a_weaker_beacon_under_a_stronger_one() {
    let dir = scratch_dir("cancel");
    let wav = dir.join("two.wav");
    let wav = wav.to_str().unwrap();
    let args = ["simulate", "audio", "-o", wav, "--id", "0x1a2b,0x3c4d", "--level-dbfs", "-20,-30"];
    let out = run(&[&args[..], &["--clock-ppm", "15000,-15000", "--seconds", "3", "--snr-db", "25"]].concat());
    assert!(out.status.success(), "simulate: {}", text(&out.stderr));
    let v = decode_json(wav, &[]);
    let beacons = v["beacons"].as_array().unwrap();
    let ids: Vec<&str> = beacons.iter().map(|b| b["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["0x1a2b", "0x3c4d"], "{beacons:?}");
    for (b, level) in beacons.iter().zip([-20.0, -30.0]) {
        let dbfs = b["amplitude_dbfs"].as_f64().unwrap();
        assert!((dbfs - level).abs() < 1.0, "{}: {dbfs} dBFS for {level}", b["id"]);
        // 3 s of 74 frames a second, less the stronger's lock for the weaker.
        assert!(b["frames_ok"].as_u64().unwrap() > 180, "{b}");
    }
    let v = decode_json(wav, &["--cancel", "0"]);
    let ids: Vec<&str> = v["beacons"].as_array().unwrap().iter().map(|b| b["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["0x1a2b"]);
    let out = run(&["decode-audio", wav, "--cancel", "9"]);
    assert!(!out.status.success() && text(&out.stderr).contains("--cancel"), "{}", text(&out.stderr));
}

/// Lamps at 4000 and 2000 chips/s, the slower 10 dB under: `--chip-rate 4000,2000` hears both, the slower
/// under the faster at its own rate; `--chip-rate auto` finds both rates and says so; one rate hears one;
/// a bad list is one line.
#[test]
fn decode_audio_hears_beacons_at_several_chip_rates() {
    let dir = scratch_dir("rates");
    let wav = dir.join("two.wav");
    let wav = wav.to_str().unwrap();
    let args = ["simulate", "audio", "-o", wav, "--id", "0x1a2b,0x3c4d", "--level-dbfs", "-20,-30"];
    let more = ["--chip-rate", "4000,2000", "--clock-ppm", "6000,-11000", "--seconds", "3", "--snr-db", "15"];
    let out = run(&[&args[..], &more].concat());
    assert!(out.status.success(), "simulate: {}", text(&out.stderr));
    let truth = [("0x1a2b", -20.0, 4024.0, 0u64), ("0x3c4d", -30.0, 1978.0, 1)];
    for rates in ["4000,2000", "auto"] {
        let out = run(&["decode-audio", wav, "--json", "--chip-rate", rates]);
        assert!(out.status.success(), "{rates}: {}", text(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let beacons = v["beacons"].as_array().unwrap();
        assert_eq!(beacons.len(), 2, "{rates}: {beacons:?}");
        for (b, (id, level, rate, under)) in beacons.iter().zip(truth) {
            assert_eq!(b["id"], id, "{rates}");
            assert!((b["amplitude_dbfs"].as_f64().unwrap() - level).abs() < 1.0, "{rates}: {b}");
            assert!((b["chip_rate_hz"].as_f64().unwrap() / rate - 1.0).abs() < 1e-3, "{rates}: {b}");
            assert_eq!(b["under"].as_u64(), Some(under), "{rates}: {b}");
            // 3 s of 74.5 (or 36.6) frames a second, less the time to lock.
            assert!(b["frames_ok"].as_f64().unwrap() > 0.9 * 3.0 * rate / 54.0, "{rates}: {b}");
        }
        assert_eq!(v["chip_rates_hz"].as_array().unwrap().len(), 2, "{rates}");
        if rates == "auto" {
            // The rates said, to a tenth of a chip a second: each within 0.1 % of the truth.
            let stderr = text(&out.stderr);
            let said = stderr.split("chip rates found in its first 3.0 s: ").nth(1).expect("the rates said");
            let said: Vec<f64> = said.trim().split(',').map(|r| r.parse().unwrap()).collect();
            let near = |r: f64, t: f64| (r / t - 1.0).abs() < 1e-3;
            assert!(said.len() == 2 && near(said[0], 4024.0) && near(said[1], 1978.0), "{stderr}");
        }
    }
    let v = decode_json(wav, &[]);
    let ids: Vec<&str> = v["beacons"].as_array().unwrap().iter().map(|b| b["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["0x1a2b"], "one rate");
    let human = run(&["decode-audio", wav, "--chip-rate", "4000,2000"]);
    assert!(text(&human.stdout).contains("chip rates 4024."), "{}", text(&human.stdout));
    let silence = dir.join("silence.wav");
    std::fs::write(&silence, [wav_header(1, 1, 16, 48_000, 96_000), vec![0; 96_000]].concat()).unwrap();
    let silence = silence.to_str().unwrap();
    for (bad, says) in [
        (vec![wav, "--chip-rate", "4000,abc"], "not a finite number"),
        (vec![wav, "--chip-rate", "4000,10"], "10 is outside 100 to 100000"),
        (vec![wav, "--chip-rate", "1000,2000,3000,4000,5000"], "5 rates given; at most 4"),
        (vec![wav, "--chip-rate", "4000,2000,4050"], "4000 and 4050 are one rate"),
        (vec![wav, "--chip-rate", "4000,2000", "--mode", "nrz-pattern"], "only in manchester mode"),
        (vec![silence, "--chip-rate", "auto"], "found no rate"),
    ] {
        let out = run(&[&["decode-audio"][..], &bad].concat());
        let stderr = text(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(says) && stderr.lines().filter(|l| !l.is_empty()).count() <= 2,
            "{bad:?}: {stderr}"
        );
    }
    let out = run(&["listen", "--chip-rate", "auto", "--seconds", "1"]);
    assert!(!out.status.success() && text(&out.stderr).contains("give the rates"), "{}", text(&out.stderr));
    let out = run(&[&args[..], &["--chip-rate", "4000,2000,1000"]].concat());
    assert!(!out.status.success() && text(&out.stderr).contains("3 rates for 2 beacons"), "{}", text(&out.stderr));
}

#[test]
fn human_summary_names_the_beacon() {
    let dir = scratch_dir("summary");
    let wav = dir.join("a.wav");
    let wav = wav.to_str().unwrap();
    assert!(run(&["simulate", "audio", "-o", wav, "--seconds", "1"]).status.success());
    let out = run(&["decode-audio", wav]);
    assert!(out.status.success());
    let s = text(&out.stdout);
    assert!(s.contains("0x1234") && s.contains("frames ok") && s.contains("48000 Hz"), "{s}");
    let paper = run(&["decode-audio", wav, "--decoder", "paper", "--json"]);
    let v: Value = serde_json::from_slice(&paper.stdout).unwrap();
    assert_eq!(v["decoder"], "paper");
    assert_eq!(v["beacons"][0]["id"], "0x1234");
}

#[test]
fn stereo_files_say_which_channel() {
    let dir = scratch_dir("stereo");
    let mono = dir.join("m.wav");
    assert!(run(&["simulate", "audio", "-o", mono.to_str().unwrap(), "--seconds", "1"]).status.success());
    // Make a stereo file: silence on the left, the beacon on the right.
    let bytes = std::fs::read(&mono).unwrap();
    let data = &bytes[44..];
    let mut stereo = wav_header(1, 2, 16, 48_000, 2 * data.len());
    for s in data.chunks_exact(2) {
        stereo.extend_from_slice(&[0, 0]);
        stereo.extend_from_slice(s);
    }
    let path = dir.join("s.wav");
    std::fs::write(&path, stereo).unwrap();
    let path = path.to_str().unwrap();
    let left = run(&["decode-audio", path, "--json"]);
    assert!(text(&left.stderr).contains("channel 0 of 2"), "{}", text(&left.stderr));
    let v: Value = serde_json::from_slice(&left.stdout).unwrap();
    assert!(v["beacons"].as_array().unwrap().is_empty());
    let v = decode_json(path, &["--channel", "1"]);
    assert_eq!(v["beacons"][0]["id"], "0x1234");
    assert_eq!(v["channel"], 1);
    let out = run(&["decode-audio", path, "--channel", "2"]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("channel 2"), "{}", text(&out.stderr));
}

#[test]
fn bad_input_is_one_line_and_a_non_zero_exit() {
    let dir = scratch_dir("bad");
    let good = dir.join("good.wav");
    assert!(run(&["simulate", "audio", "-o", good.to_str().unwrap(), "--seconds", "0.2"]).status.success());
    let bytes = std::fs::read(&good).unwrap();
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("text", b"this is not audio".to_vec(), "not a WAV"),
        ("empty", Vec::new(), "not a WAV"),
        ("truncated", bytes[..bytes.len() / 2].to_vec(), "truncated"),
        ("header only", bytes[..44].to_vec(), "truncated"),
    ];
    let mut zero = bytes[..44].to_vec();
    zero[40..44].copy_from_slice(&0u32.to_le_bytes());
    cases.push(("zero samples", zero, "no samples"));
    let mut nan = bytes[..44].to_vec();
    nan[20..22].copy_from_slice(&3u16.to_le_bytes()); // IEEE float
    nan[34..36].copy_from_slice(&32u16.to_le_bytes());
    nan[32..34].copy_from_slice(&4u16.to_le_bytes());
    nan[40..44].copy_from_slice(&8u32.to_le_bytes());
    nan.extend_from_slice(&0.5f32.to_le_bytes());
    nan.extend_from_slice(&f32::NAN.to_le_bytes());
    cases.push(("NaN", nan, "not a finite number"));
    for (name, content, expect) in cases {
        let path = dir.join(format!("{name}.wav"));
        std::fs::write(&path, content).unwrap();
        let out = run(&["decode-audio", path.to_str().unwrap()]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(expect), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = run(&["decode-audio", dir.join("missing.wav").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("missing.wav"));
    let out = run(&["decode-audio", good.to_str().unwrap(), "--chip-rate", "30000"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("half the sample rate"), "{}", text(&out.stderr));
    let out = run(&["simulate", "audio", "-o", dir.join("x.wav").to_str().unwrap(), "--chip-rate", "30000"]);
    assert_eq!(out.status.code(), Some(1));
    let out =
        run(&["simulate", "audio", "-o", dir.join("x.wav").to_str().unwrap(), "--mode", "tone", "--id", "0x1234"]);
    assert_eq!(out.status.code(), Some(1));
    let out = run(&["simulate", "audio", "-o", dir.join("no/such/folder/x.wav").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot write"), "{}", text(&out.stderr));
    let out = run(&["decode-audio", good.to_str().unwrap(), "--mode", "morse"]);
    assert_eq!(out.status.code(), Some(2), "a usage error");
}

#[test]
fn every_sample_format_decodes() {
    let dir = scratch_dir("formats");
    let wav = dir.join("f.wav");
    assert!(run(&["simulate", "audio", "-o", wav.to_str().unwrap(), "--float", "--seconds", "1"]).status.success());
    let v = decode_json(wav.to_str().unwrap(), &[]);
    assert_eq!(v["beacons"][0]["id"], "0x1234");
    // 8-bit and 24-bit versions of the same signal, written here from the float samples.
    let bytes = std::fs::read(&wav).unwrap();
    let floats: Vec<f32> = bytes[44..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    for bits in [8u16, 24, 32] {
        let width = usize::from(bits / 8);
        let mut out = wav_header(1, 1, bits, 48_000, floats.len() * width);
        for &x in &floats {
            match bits {
                8 => out.push(((f64::from(x) * 127.0).round() + 128.0) as u8),
                24 => out.extend_from_slice(&(((f64::from(x) * 8_388_607.0).round() as i32).to_le_bytes()[..3])),
                _ => out.extend_from_slice(&((f64::from(x) * 2_147_483_647.0).round() as i32).to_le_bytes()),
            }
        }
        let path = dir.join(format!("i{bits}.wav"));
        std::fs::write(&path, out).unwrap();
        let v = decode_json(path.to_str().unwrap(), &[]);
        assert_eq!(v["beacons"][0]["id"], "0x1234", "{bits}-bit");
    }
}
