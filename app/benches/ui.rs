//! The window's CPU time a frame: `logic` (events, the copy of the capture's last seconds, the meter) and
//! `ui` (layout of every panel, the waveform decimated to the plot's width), plus egui's tessellation into
//! triangles, with a live 48 kHz simulated capture running behind it. The GPU's part is not counted. The
//! survey view is measured on the demo survey and on a survey of 10,000 fingerprints, a heatmap drawn (worked
//! out once by its job, off the UI thread, then drawn from its texture every frame). The Localize view is
//! measured against a survey of 100,000 fingerprints while it follows the capture (a step located every
//! 0.5 s; its fingerprints drawn from an image made once by the map's job).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey::gui::{LumiApp, SessionCommand, Settings, SourceKind, ViewId};
use lumisurvey_core::sim::SurveyScene;

fn frame(ctx: &egui::Context, app: &mut LumiApp) -> usize {
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1280.0, 800.0))),
        ..Default::default()
    };
    let output = ctx.run_ui(input, |ui| {
        app.logic(ui.ctx());
        app.show(ui);
    });
    ctx.tessellate(output.shapes, output.pixels_per_point).len()
}

fn ui_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("ui frame, live 48 kHz capture");
    for window_s in [0.02, 1.0, 10.0] {
        let ctx = egui::Context::default();
        let settings = Settings { source: SourceKind::Simulated, window_s, ..Settings::default() };
        let mut app = LumiApp::with_data_dir(settings, std::env::temp_dir().join("lumisurvey-bench-ui"));
        app.apply(SessionCommand::Start);
        // Fill the view before measuring.
        std::thread::sleep(Duration::from_secs_f64(window_s + 0.5));
        for _ in 0..10 {
            frame(&ctx, &mut app);
        }
        group.bench_function(format!("{window_s} s window"), |b| b.iter(|| frame(&ctx, &mut app)));
    }
    group.finish();
}

fn survey_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("ui frame, survey view, live 48 kHz capture");
    let dir = std::env::temp_dir().join("lumisurvey-bench-ui");
    let large = SurveyScene { grid_m: (80.0f64 / 10_000.0).sqrt(), ..SurveyScene::default() }.ideal_survey();
    for (name, survey) in [("demo, 282 fingerprints", None), ("10,000 fingerprints", Some(large))] {
        let ctx = egui::Context::default();
        let settings = Settings { source: SourceKind::Simulated, view: ViewId::Survey, ..Settings::default() };
        let mut app = LumiApp::with_data_dir(settings, dir.clone());
        if let Some(mut survey) = survey {
            // The demo's floor and plan, the larger survey's fingerprints.
            survey.floors.clone_from(&app.survey().doc().survey.floors);
            app.open_unsaved_survey(survey);
        }
        app.apply(SessionCommand::Start);
        std::thread::sleep(Duration::from_millis(500));
        for _ in 0..10 {
            frame(&ctx, &mut app);
        }
        group.bench_function(name, |b| b.iter(|| frame(&ctx, &mut app)));
    }
    group.finish();
}

fn localize_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("ui frame, localize view, live 48 kHz capture");
    let dir = std::env::temp_dir().join("lumisurvey-bench-ui");
    let mut large = SurveyScene { grid_m: (80.0f64 / 101_000.0).sqrt(), ..SurveyScene::default() }.ideal_survey();
    assert!(large.fingerprints.len() >= 100_000);
    let ctx = egui::Context::default();
    let settings = Settings { source: SourceKind::Simulated, view: ViewId::Localize, ..Settings::default() };
    let mut app = LumiApp::with_data_dir(settings, dir);
    large.floors.clone_from(&app.survey().doc().survey.floors);
    app.open_unsaved_survey(large);
    app.apply(SessionCommand::Start);
    // The map's job indexes the survey and draws its fingerprints; then the track runs for a few steps.
    let started = std::time::Instant::now();
    while app.localize().loaded().is_none() && started.elapsed() < Duration::from_secs(60) {
        frame(&ctx, &mut app);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(app.localize().loaded().is_some(), "the map did not load");
    for _ in 0..100 {
        frame(&ctx, &mut app);
        std::thread::sleep(Duration::from_millis(20));
    }
    group.bench_function("100,000 fingerprints", |b| b.iter(|| frame(&ctx, &mut app)));
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(Duration::from_secs(5));
    targets = ui_frame, survey_frame, localize_frame
}
criterion_main!(benches);
