//! The demo survey the app opens first, `surveys/demo.ron`, and its floor plan, `assets/demo_floor.png`:
//! `make demo` rewrites both (`--ignored`); the plain test checks the committed survey is the simulator's.
//!
//! The demo is recorded as a photodiode hears it: every grid point a 2 s capture of all six lamps summed,
//! decoded by the production decoder (`SurveyScene::rendered_survey`).

use std::sync::atomic::AtomicU64;

use lumisurvey_core::sim::SurveyScene;
use lumisurvey_core::survey;
use lumisurvey_tests::workspace_root;
use plotters::prelude::*;

/// The demo: the default scene (10 x 8 m office, 6 lamps, 0.5 m grid, 2 s a point), with its plan.
fn demo() -> survey::Survey {
    let mut s = SurveyScene::default().rendered_survey().expect("the default scene decodes");
    name_it(&mut s);
    s
}

fn name_it(s: &mut survey::Survey) {
    s.name = "demo office".into();
    s.floors[0].plan = Some("../assets/demo_floor.png".into());
}

#[test]
fn the_committed_demo_survey_is_the_simulators() {
    let path = workspace_root().join("surveys/demo.ron");
    let committed = survey::load(&path).expect("surveys/demo.ron loads");
    assert!(survey::validate(&committed).is_empty(), "{:?}", survey::validate(&committed));
    let plan = workspace_root().join("surveys").join(committed.floors[0].plan.as_deref().unwrap_or_default());
    assert!(plan.exists(), "{} is missing", plan.display());
    // Rendering all 320 points takes a while in the test profile: every fifteenth is rendered again and
    // compared, and the rest of the survey (floors, beacons, notes) must be the simulator's exactly.
    let scene = SurveyScene::default();
    let grid = scene.grid();
    let picked: Vec<usize> = (0..grid.len()).step_by(15).collect();
    let heard = scene.rendered_points(&picked, &AtomicU64::new(0)).expect("the default scene decodes");
    for (&i, heard) in picked.iter().zip(heard) {
        let at = grid[i];
        let found = committed.fingerprints.iter().find(|f| (f.x_m, f.y_m) == at);
        match found {
            Some(f) => assert_eq!(f.heard, heard, "the fingerprint at {at:?} differs: run make demo"),
            None => assert!(heard.is_empty(), "no fingerprint at {at:?}, but it hears {heard:?}: run make demo"),
        }
    }
    let mut bare = committed.clone();
    bare.fingerprints.clear();
    let mut expected = scene.empty_survey();
    expected.notes = bare.notes.clone();
    name_it(&mut expected);
    assert_eq!(bare, expected, "surveys/demo.ron's floors or beacons differ from the simulator's: run make demo");
    assert!(bare.notes.contains("rendered"), "{}", bare.notes);
}

#[test]
#[ignore = "rewrites surveys/demo.ron and assets/demo_floor.png: make demo"]
fn write_the_demo() {
    let s = demo();
    survey::save(&workspace_root().join("surveys/demo.ron"), &s).expect("the demo saved");
    draw_plan(&s, &workspace_root().join("assets/demo_floor.png"));
}

/// A plain office plan: walls with a door, desks, and the lamps overhead as circles.
fn draw_plan(s: &survey::Survey, path: &std::path::Path) {
    lumisurvey_tests::register_plot_font();
    let floor = &s.floors[0];
    let (w, h) = floor.plan_size_px.expect("the plan's size");
    let t = floor.plan_from_floor;
    let px = |x: f64, y: f64| {
        let (u, v) = t.plan_from_floor(x, y);
        (u.round() as i32, v.round() as i32)
    };
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&RGBColor(250, 248, 242)).expect("draw");
    let wall = ShapeStyle { color: RGBColor(60, 60, 60).to_rgba(), filled: false, stroke_width: 6 };
    let (room_w, room_d) = (10.0, 8.0);
    // Walls, with a 1 m door in the bottom wall.
    for segment in [
        [(0.0, 0.0), (4.0, 0.0)],
        [(5.0, 0.0), (room_w, 0.0)],
        [(room_w, 0.0), (room_w, room_d)],
        [(room_w, room_d), (0.0, room_d)],
        [(0.0, room_d), (0.0, 0.0)],
    ] {
        let points: Vec<_> = segment.iter().map(|&(x, y)| px(x, y)).collect();
        root.draw(&PathElement::new(points, wall)).expect("draw");
    }
    let desk = RGBColor(205, 190, 160).filled();
    for &(x, y) in &[(1.0, 1.0), (1.0, 3.2), (1.0, 5.4), (6.5, 1.0), (6.5, 3.2), (6.5, 5.4)] {
        root.draw(&Rectangle::new([px(x, y + 1.2), px(x + 2.4, y)], desk)).expect("draw");
    }
    let label = ("sans-serif", 13).into_font().color(&RGBColor(40, 40, 120));
    for b in &s.beacons {
        let Some((x, y, _)) = b.position_m else { continue };
        let c = px(x, y);
        root.draw(&Circle::new(c, 9, RGBColor(250, 200, 40).filled())).expect("draw");
        root.draw(&Circle::new(c, 9, RGBColor(120, 90, 0).stroke_width(2))).expect("draw");
        root.draw(&Text::new(format!("{} {}", b.label, b.id), (c.0 + 12, c.1 - 6), label.clone())).expect("draw");
    }
    root.draw(&Text::new("demo office, 10 x 8 m", (40, 12), ("sans-serif", 16).into_font())).expect("draw");
    root.present().expect("the plan written");
}
