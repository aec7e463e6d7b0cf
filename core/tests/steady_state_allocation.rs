//! The streaming decoders allocate nothing once running: a counting global allocator watches `push` after a
//! warm-up second. (Its own test binary, since a global allocator is for the whole binary.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
use lumisurvey_core::frame::{BeaconId, Mode};
use lumisurvey_core::sim::{AudioScenario, Beacon};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn push_allocates_nothing_in_steady_state() {
    // The last under a stronger Manchester beacon: the decoder cancels that one to hear it.
    let stronger = Beacon { clock_ppm: -9_000.0, start_chip: 17.0, ..Beacon::new("0x0a0b".parse().unwrap()) };
    let cases = [
        (Mode::Manchester, "0x1234", None),
        (Mode::NrzPattern, "p:0f3a9c55", None),
        (Mode::Tone, "f:2500", None),
        (Mode::Manchester, "0x1234", Some((stronger.clone(), -22.0))),
        // And tones heard on the residual beside it.
        (Mode::Manchester, "0x1234", Some((Beacon::new("f:3000".parse().unwrap()), -26.0))),
    ];
    for (k, (mode, id, other)) in cases.into_iter().enumerate() {
        let beacon = Beacon { clock_ppm: 7_000.0, ..Beacon::new(id.parse().unwrap()) };
        let s = AudioScenario {
            seconds: 3.0,
            flicker_db: Some(10.0),
            level_dbfs: -30.0,
            others: other.into_iter().collect(),
            ..AudioScenario::new(beacon)
        };
        let x = s.render();
        let config = DecoderConfig { mode, tones: k == 4, ..DecoderConfig::new(48_000.0) }.check().unwrap();
        let mut decoder = RobustDecoder::new(&config);
        let mut out = Vec::with_capacity(10_000);
        let (warm, rest) = x.split_at(48_000);
        decoder.push(warm, &mut out);
        let before = out.len();
        ALLOCATIONS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        for chunk in rest.chunks(480) {
            decoder.push(chunk, &mut out);
        }
        COUNTING.store(false, Ordering::Relaxed);
        assert!(out.len() > before + 20, "{mode}: the decoder kept decoding ({} detections)", out.len() - before);
        assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), 0, "{mode}: allocations in steady state");
        // (A tone's ID is the frequency heard, its clock's.)
        for b in std::iter::once(&s.beacon).chain(s.others.iter().map(|(b, _)| b)).filter(|_| mode != Mode::Tone) {
            let heard = |d: &&lumisurvey_core::audio::Detection| match b.id {
                BeaconId::Tone(_) => matches!(d.id, BeaconId::Tone(_)),
                id => d.id == id,
            };
            assert!(out[before..].iter().any(|d| heard(&d)), "{mode}: {} not heard", b.id);
        }
    }
}
