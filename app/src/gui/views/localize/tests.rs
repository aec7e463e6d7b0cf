//! The Localize view alone: the embedded demo survey offered as the open one, a 30 s simulated walk through
//! its room (every lamp summed at the photodiode, a fixed seed) decoded beforehand and fed to the view a
//! frame's worth at a time on the capture's own clock, jobs run as they start. Nothing waits on a clock.

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use lumisurvey_core::audio::{Detection, RobustDecoder};
use lumisurvey_core::localize::Method;
use lumisurvey_core::sim::SurveyScene;
use lumisurvey_core::survey::{Survey, load_str};

use super::tracking::Truth;
use super::{LocalizeAction, LocalizeCommand, LocalizeView};
use crate::gui::actions::ActionStates;
use crate::gui::command::Command;
use crate::gui::session::Session;
use crate::gui::settings::{Settings, SourceKind};
use crate::gui::views::survey::DEMO_SURVEY;
use crate::gui::views::{View, alone};

type Alone = alone::Alone<LocalizeView>;

fn demo() -> Survey {
    load_str(DEMO_SURVEY, "surveys/demo.ron").unwrap()
}

fn harness() -> Harness<'static, Alone> {
    let mut view = LocalizeView::default();
    let survey = demo();
    view.offer_open_survey(7, &survey, None);
    let settings = Settings { source: SourceKind::Walk, ..Settings::default() };
    let mut h = Alone::new(view, Session::default(), settings).harness([1100.0, 700.0]);
    h.run_steps(2);
    h
}

/// A 30 s walk through the demo office and what the production decoder heard of it.
fn walk() -> (Truth, Vec<Detection>) {
    let scene = SurveyScene::default();
    let walk = scene.walk_through(&demo(), 30.0, 0.8, 4).unwrap();
    let samples = scene.walk_capture(&walk, 30.0, 4).render();
    let config = scene.decoder_config().unwrap();
    let detections = RobustDecoder::new(&config).decode(&samples).detections;
    (Truth { walk }, detections)
}

/// Feeds `detections` to the view as a capture would, 40 ms a frame, each 30 ms after it started.
fn play(h: &mut Harness<'static, Alone>, detections: &[Detection], until_s: f64) {
    let (mut next, mut now) = (0, 0.0);
    while now < until_s {
        now += 0.04;
        let ready = detections[next..].iter().take_while(|d| d.t_s + 0.03 <= now).count();
        h.state_mut().view.follow(&detections[next..next + ready], now);
        next += ready;
    }
    h.run_steps(2);
}

#[test]
fn it_follows_a_simulated_walk_through_the_demo_office() {
    let mut h = harness();
    h.get_by_label_contains("the open survey: 294 fingerprints, 6 beacons");
    let (truth, detections) = walk();
    h.state_mut().view.tracking.set_truth(Some(truth));
    play(&mut h, &detections, 30.0);
    let (median, steps) = h.state().view.tracking().median_error_m().expect("steps located");
    eprintln!("weighted kNN live: median {median:.2} m over {steps} steps");
    assert!(steps >= 50 && median < 2.0, "median {median:.2} m over {steps} steps");
    h.get_by_label_contains("against the simulated walk: median");
    let latest = h.state().view.tracking().latest().cloned().expect("a step");
    if latest.estimate.is_some() {
        h.get_by_label_contains("uncertainty");
        h.get_by_label("nearest fingerprints");
        assert!(h.query_all_by_label_contains("0x010").next().is_some(), "the beacons used are listed");
    } else {
        h.get_by_label_contains("nothing heard that the map knows");
    }
}

#[test]
fn the_method_switch_changes_the_estimate_and_a_click_gives_the_error() {
    let mut h = harness();
    let (truth, detections) = walk();
    h.state_mut().view.tracking.set_truth(Some(truth));
    play(&mut h, &detections, 12.0);
    let position = |h: &Harness<'static, Alone>| {
        h.state().view.tracking().latest().and_then(|s| s.estimate.as_ref()).map(|e| e.position_m).unwrap()
    };
    let wknn = position(&h);
    h.get_by_role_and_label(Role::RadioButton, "kNN").click();
    h.run_steps(2);
    assert_eq!(h.state().view.tracking().config().locate.method, Method::Knn);
    let knn = position(&h);
    assert_ne!(wknn, knn, "the latest estimate is located again with the new method");
    let mut states = ActionStates::default();
    h.state().view.action_states(&mut states);
    assert_eq!(states.get(LocalizeAction::ToggleMethod.into()).text.as_deref(), Some("Switch to weighted kNN"));

    // The true spot, clicked 1 m east of the estimate: the error says 1.00 m.
    let (x, y, _) = knn;
    h.state_mut().asked.clear();
    h.state_mut().apply(LocalizeCommand::ClickTruth(x + 1.0, y));
    assert!(h.state().asked.is_empty(), "a click asks nothing of the window: {:?}", h.state().asked);
    h.run_steps(2);
    h.get_by_label("1.00 m from the spot clicked");
}

#[test]
fn a_walk_is_started_as_the_sessions_source_and_needs_a_map() {
    let mut h = harness();
    h.get_by_role_and_label(Role::Button, "Simulated walk").click();
    h.run_steps(2);
    let asked = &h.state().asked;
    assert!(
        matches!(asked.as_slice(), [Command::Session(crate::gui::session::SessionCommand::PlayWalk(_))]),
        "{asked:?}"
    );
    assert!(h.state().view.tracking().truth().is_some());

    // With no survey offered there is nothing to walk through: the action is off.
    let view = LocalizeView::default();
    let mut states = ActionStates::default();
    view.action_states(&mut states);
    assert!(!states.is_enabled(LocalizeAction::Walk.into()));
}

#[test]
fn gp_bayes_fits_the_models_and_follows_the_walk_with_an_ellipse() {
    let mut h = harness();
    h.get_by_role_and_label(Role::RadioButton, "GP Bayes").click();
    h.run_steps(3);
    assert_eq!(h.state().view.bayes(), (true, false));
    let b = h.state().view.tracking().bayes().expect("the light map in use");
    assert_eq!(b.light.beacons().len(), 6);
    h.get_by_label_contains("6 beacons modelled");
    let (truth, detections) = walk();
    h.state_mut().view.tracking.set_truth(Some(truth));
    play(&mut h, &detections, 30.0);
    let (median, steps) = h.state().view.tracking().median_error_m().expect("steps located");
    eprintln!("GP Bayes live: median {median:.2} m over {steps} steps");
    // The live filter, unsmoothed (the command line's track smooths): measured 0.32 m over 59 steps.
    assert!(steps >= 50 && median < 1.0, "median {median:.2} m over {steps} steps");
    let latest = h.state().view.tracking().latest().and_then(|s| s.estimate.clone()).expect("an estimate");
    assert!(latest.ellipse.is_some());
    h.get_by_label_contains("ellipse");
    assert!(!h.state().view.tracking().bayes().unwrap().cloud.is_empty(), "the particles to draw");
    // The switch goes on round: Bayes, then kNN.
    let mut states = ActionStates::default();
    h.state().view.action_states(&mut states);
    assert_eq!(states.get(LocalizeAction::ToggleMethod.into()).text.as_deref(), Some("Switch to kNN"));
    h.get_by_role_and_label(Role::RadioButton, "kNN").click();
    h.run_steps(2);
    assert_eq!(h.state().view.bayes(), (false, false));
    assert!(h.state().view.tracking().bayes().is_none());
    assert_eq!(h.state().view.tracking().config().window_s, 2.0, "nearest match's window again");
    // Chosen again, the light map made before is used; clearing the trail keeps the method.
    h.get_by_role_and_label(Role::RadioButton, "GP Bayes").click();
    h.run_steps(3);
    assert!(h.state().view.tracking().bayes().is_some());
    h.state_mut().apply(LocalizeCommand::ClearTrail);
    h.run_steps(2);
    assert!(h.state().view.tracking().bayes().is_some(), "the filter starts afresh, still Bayes");
    assert_eq!(h.state().view.tracking().config().window_s, 0.5);
}
