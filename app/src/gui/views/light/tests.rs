//! The Light-field view alone, on the embedded demo survey: its models fit by a job run at once, the field
//! drawn, another beacon and layer chosen, a recording's bit error rate counted.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use super::{Layer, LightCommand, LightView};
use crate::gui::session::Session;
use crate::gui::settings::Settings;
use crate::gui::views::alone;
use crate::gui::views::survey::DEMO_SURVEY;

type Alone = alone::Alone<LightView>;

fn harness() -> Harness<'static, Alone> {
    let mut view = LightView::default();
    let survey = lumisurvey_core::survey::load_str(DEMO_SURVEY, "surveys/demo.ron").unwrap();
    view.offer_open_survey(3, &survey);
    let mut h = Alone::new(view, Session::default(), Settings::default()).harness([1200.0, 800.0]);
    h.run_steps(2);
    h
}

fn apply(h: &mut Harness<'static, Alone>, command: LightCommand) {
    h.state_mut().apply(command);
    h.run_steps(3);
}

#[test]
fn the_demo_surveys_light_is_fit_and_drawn() {
    let mut h = harness();
    h.get_by_label_contains("Fit the open survey's light-field models");
    h.get_by_role_and_label(Role::Button, "Fit the light-field models").click();
    h.run_steps(4);
    let fitted = h.state().view.fitted.as_ref().expect("the models");
    assert_eq!(fitted.models.len(), 6);
    assert_eq!(fitted.generation, 3);
    // The first beacon's mean over the plan, one texture, and its readings against distance.
    h.get_by_label_contains("6 models fit to");
    let drawn = h.state().view.image.clone().expect("the field drawn");
    let (key, (lo, hi)) = (drawn.key, drawn.range);
    assert_eq!(key.3, Layer::Mean);
    assert!(lo < hi && hi < 0.0 && lo > -120.0, "{lo} to {hi} dBFS");
    let rows = &h.state().view.fitted.as_ref().unwrap().strength[0];
    assert!(rows.len() > 50 && rows.windows(2).all(|w| w[0][0] <= w[1][0]), "Fig. 8's rows, nearest first");
    // Close to the lamp, the model reads what was read, within its noise and a dB.
    let (reading, mean) = (rows[0][1], rows[0][2]);
    assert!((reading - mean).abs() < 1.0, "{reading} against the model's {mean}");
    // The standard deviation of the second beacon at 2 m up.
    let second = h.state().view.fitted.as_ref().unwrap().models[1].0.beacon;
    apply(&mut h, LightCommand::Choose(second));
    apply(&mut h, LightCommand::Show(Layer::Std));
    apply(&mut h, LightCommand::SetHeight(2.0));
    let drawn = h.state().view.image.clone().expect("the field drawn");
    let (key, (lo, hi)) = (drawn.key, drawn.range);
    assert_eq!((key.1, key.2, key.3), (second, 2000, Layer::Std));
    assert!(lo >= 0.0 && lo < hi, "{lo} to {hi} dB");
    h.get_by_label_contains("standard deviation");
}

#[test]
fn a_recordings_bit_error_rate_is_counted_for_the_chosen_beacon() {
    let dir = std::env::temp_dir().join(format!("lumisurvey-light-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wav = dir.join("fade.wav");
    // A beacon fading by 30 dB over 8 s, as `make figures` records it for Fig. 9.
    let beacon = lumisurvey_core::sim::Beacon::new(lumisurvey_core::frame::BeaconId::Manchester(0x1234));
    let scenario = lumisurvey_core::sim::AudioScenario {
        seconds: 8.0,
        snr_db: Some(16.0),
        fade_db: 30.0,
        ..lumisurvey_core::sim::AudioScenario::new(beacon)
    };
    let samples = scenario.render();
    let format = lumisurvey_core::audio::wav::SampleFormat::Float32;
    lumisurvey_core::audio::wav::write_wav(&wav, &samples, 48_000, format).unwrap();
    let mut h = harness();
    apply(&mut h, LightCommand::Fit);
    apply(&mut h, LightCommand::Choose(lumisurvey_core::frame::BeaconId::Manchester(0x1234)));
    apply(&mut h, LightCommand::Recording(wav.clone()));
    let (_, id, curve) = h.state().view.curve.clone().expect("a curve");
    assert_eq!(id.to_string(), "0x1234");
    assert!(curve.sub_packages > 100 && curve.threshold_dbfs.is_some(), "{curve:?}");
    h.get_by_label_contains("no wrong bit above");
    let _ = std::fs::remove_dir_all(&dir);
}
