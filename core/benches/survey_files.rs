//! Survey files at scale.
//!
//! - A campus map on disk, loaded: 10^6 fingerprints of 36 lamps over 200 x 125 m (0.158 m grid; most points
//!   hear one lamp or none), 167 MB of RON, as `lumisurvey simulate survey --room 200x125 --beacons 36
//!   --grid-m 0.158` writes it. Criterion times `survey::load`; a counting allocator (this bench's own global
//!   allocator) reports the heap it needs at its peak and what the loaded survey holds, printed before the
//!   timing. Targets: at most 1 s and 300 MB.
//! - Two surveys of 160,000 fingerprints and 60,000 beacons merged (a 200 x 200 m room at 0.5 m, two seeds):
//!   quadratic once (58 s for the fingerprints alone).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::sim::SurveyScene;
use lumisurvey_core::survey;

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let live = LIVE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(live, Ordering::Relaxed);
}

#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        grew(new_size);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn campus_load(c: &mut Criterion) {
    let scene = SurveyScene { width_m: 200.0, depth_m: 125.0, beacons: 36, grid_m: 0.158, ..SurveyScene::default() };
    let dir = std::env::temp_dir().join(format!("lumisurvey-bench-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let path = dir.join("campus.ron");
    {
        let survey = scene.ideal_survey();
        survey::save(&path, &survey).expect("saved");
    }
    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let survey = survey::load(&path).expect("loaded");
    let (held, peak) = (LIVE.load(Ordering::Relaxed) - before, PEAK.load(Ordering::Relaxed) - before);
    let n = survey.fingerprints.len();
    let heard: usize = survey.fingerprints.iter().map(|f| f.heard.len()).sum();
    eprintln!(
        "campus: {n} fingerprints ({:.2} lamps heard a point), {:.0} MB of RON; load: heap at its peak {:.0} MB, \
         the survey holds {:.0} MB ({:.0} bytes a fingerprint)",
        heard as f64 / n as f64,
        bytes as f64 / 1e6,
        peak as f64 / 1e6,
        held as f64 / 1e6,
        held as f64 / n as f64
    );
    drop(survey);
    let mut group = c.benchmark_group("survey load");
    group.sample_size(10);
    group.bench_function("campus 1e6, 36 lamps", |b| {
        b.iter_batched(|| (), |()| survey::load(&path).expect("loaded"), BatchSize::PerIteration);
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn merge(c: &mut Criterion) {
    // Two days of one building, and 60,000 beacons listed in both (merge once compared every pair).
    let beacons: Vec<survey::SurveyBeacon> =
        (1..=60_000u16).map(|i| survey::SurveyBeacon::new(BeaconId::Manchester(i))).collect();
    let day = |seed| {
        let mut s =
            SurveyScene { width_m: 200.0, depth_m: 200.0, grid_m: 0.5, seed, ..SurveyScene::default() }.ideal_survey();
        s.beacons.extend(beacons.iter().skip(0x0200).cloned());
        s
    };
    let (a, b) = (day(1), day(2));
    eprintln!(
        "merge: {} + {} fingerprints, {} beacons each",
        a.fingerprints.len(),
        b.fingerprints.len(),
        a.beacons.len()
    );
    let mut group = c.benchmark_group("survey merge");
    group.sample_size(10);
    group.bench_function("160,000 + 160,000 fingerprints", |bench| {
        bench.iter(|| survey::merge(&a, &b).0.fingerprints.len());
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(10)).warm_up_time(Duration::from_secs(1));
    targets = campus_load, merge
}
criterion_main!(benches);
