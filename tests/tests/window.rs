//! The window as a person sees it: `lumisurvey` started on a virtual X display (Xvfb, Mesa's software
//! OpenGL), its screen captured with `xwd` and checked for drawn panels; then Space pressed (xdotool) to
//! freeze the view, and the decode debugger captured; then F3 for the survey plan with its heatmap. A second
//! test tags a fingerprint with keys and a click, kills the app, and finds it in the journal. `make test`
//! installs Xvfb, x11-apps, imagemagick and xdotool. With `LUMISURVEY_UPDATE_DOCS=1` (`make screenshots`) the
//! pictures go to `docs/` for the README.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use lumisurvey_tests::{binary, scratch_dir, workspace_root};

/// Kills a child process when dropped, so a failed assertion leaves no display or window behind.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn need(tool: &str) {
    let found =
        Command::new("sh").args(["-c", &format!("command -v {tool}")]).output().is_ok_and(|o| o.status.success());
    assert!(found, "{tool} is missing: `make deps` installs it (see the Makefile's DEB_PACKAGES)");
}

/// Starts Xvfb (1280x800) on a free display it picks itself; returns it and the display (`:N`).
fn start_xvfb() -> (Killed, String) {
    start_xvfb_sized("1280x800x24")
}

/// Starts Xvfb with a screen of `geometry` (`WxHxDEPTH`).
fn start_xvfb_sized(geometry: &str) -> (Killed, String) {
    let mut child = Command::new("Xvfb")
        // -noreset: a killed client must not make the server reset under the next one.
        .args(["-displayfd", "1", "-screen", "0", geometry, "-nolisten", "tcp", "-noreset"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("Xvfb's stdout")).read_line(&mut line).expect("Xvfb names its display");
    let display = format!(":{}", line.trim());
    (Killed(child), display)
}

/// A screenshot of the whole display as RGB rows, also saved as PNG at `png`.
struct Shot {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Shot {
    /// On a loaded machine `xwd` now and then gives nothing (seen once in a `make test` run beside other
    /// work): the shot is taken again, up to three times.
    fn take(display: &str, png: &Path) -> Self {
        for _ in 0..3 {
            let status = Command::new("sh")
                .args(["-c", &format!("xwd -root -silent -display {display} | convert xwd:- {}", png.display())])
                .status()
                .expect("xwd and convert run");
            let ppm = Command::new("convert").arg(png).arg("ppm:-").output().expect("convert runs").stdout;
            if status.success() && !ppm.is_empty() {
                return parse_ppm(&ppm);
            }
            std::thread::sleep(std::time::Duration::from_millis(500));
        }
        panic!("the screenshot of {display} came out empty three times");
    }

    fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The number of distinct colours in a rectangle.
    fn colours_in(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> usize {
        let mut seen = std::collections::HashSet::new();
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                seen.insert(self.pixel(x, y));
            }
        }
        seen.len()
    }

    /// The share of pixels in a rectangle that differ from its most common colour (its background).
    fn ink_in(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> f64 {
        let mut counts = std::collections::HashMap::new();
        let mut total = 0usize;
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                *counts.entry(self.pixel(x, y)).or_insert(0usize) += 1;
                total += 1;
            }
        }
        let background = counts.values().copied().max().unwrap_or(0);
        1.0 - background as f64 / total.max(1) as f64
    }
}

fn parse_ppm(bytes: &[u8]) -> Shot {
    // "P6\n[# comment\n]<w> <h>\n255\n" then RGB bytes.
    let mut fields = Vec::new();
    let mut at = 0;
    while fields.len() < 4 {
        while bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        if bytes[at] == b'#' {
            while bytes[at] != b'\n' {
                at += 1;
            }
            continue;
        }
        let start = at;
        while !bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        fields.push(String::from_utf8_lossy(&bytes[start..at]).into_owned());
    }
    assert_eq!(fields[0], "P6");
    let size = |f: &str| f.parse::<usize>().expect("a PPM size");
    let (width, height) = (size(&fields[1]), size(&fields[2]));
    let rgb = bytes[at + 1..].to_vec();
    assert_eq!(rgb.len(), width * height * 3);
    Shot { width, height, rgb }
}

fn wait_for_window(display: &str, limit: Duration) -> String {
    let start = Instant::now();
    loop {
        let found = Command::new("xdotool").args(["search", "--name", "^lumisurvey$"]).env("DISPLAY", display).output();
        if let Ok(out) = found {
            if let Some(id) = String::from_utf8_lossy(&out.stdout).lines().next() {
                return id.to_owned();
            }
        }
        assert!(start.elapsed() < limit, "no window titled lumisurvey appeared within {limit:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn out_dir() -> PathBuf {
    if std::env::var_os("LUMISURVEY_UPDATE_DOCS").is_some() {
        workspace_root().join("docs")
    } else {
        scratch_dir("window")
    }
}

#[test]
fn the_window_draws_its_panels_and_freezes_into_the_debugger() {
    for tool in ["Xvfb", "xwd", "convert", "xdotool"] {
        need(tool);
    }
    let home = scratch_dir("window-home");
    let (_xvfb, display) = start_xvfb();
    let _app = start_app(&display, &home, "app.log");
    let window = wait_for_window(&display, Duration::from_secs(30));
    // Let the simulated beacon play and its frames decode.
    std::thread::sleep(Duration::from_secs(6));
    let out = out_dir();
    let live = Shot::take(&display, &out.join("screenshot_live.png"));
    let app_log = std::fs::read_to_string(home.join("app.log")).unwrap_or_default();
    assert_eq!((live.width, live.height), (1280, 800));
    // Not blank: text, plot lines and widgets in many colours, in each of the panels.
    assert!(live.colours_in(0, 0, 1280, 800) > 200, "too few colours: a blank frame?\n{app_log}");
    let panels = [
        ("source panel", (0, 30, 280, 500)),
        ("live plot", (300, 60, 1270, 650)),
        ("beacon table", (300, 690, 1270, 760)),
    ];
    for (name, (x0, y0, x1, y1)) in panels {
        let ink = live.ink_in(x0, y0, x1, y1);
        assert!(ink > 0.02, "the {name} looks empty ({:.1} % ink)\n{app_log}", 100.0 * ink);
    }

    let focus = |args: &[&str]| {
        let status = Command::new("xdotool").args(args).env("DISPLAY", &display).status().expect("xdotool runs");
        assert!(status.success(), "xdotool {args:?} failed");
    };
    focus(&["windowfocus", "--sync", &window]);
    focus(&["key", "--window", &window, "space"]);
    std::thread::sleep(Duration::from_secs(2));
    let frozen = Shot::take(&display, &out.join("screenshot_debugger.png"));
    // The debugger's toolbar and list of frames replace the live toolbar: the picture changed, and the
    // area under the plot (the list of frames and bits) has text in it.
    let changed = live.rgb.iter().zip(&frozen.rgb).filter(|(a, b)| a != b).count() as f64 / live.rgb.len() as f64;
    assert!(changed > 0.05, "Space did not change the window ({:.1} % changed)", 100.0 * changed);
    assert!(frozen.ink_in(300, 420, 1270, 520) > 0.01, "no frames listed under the frozen plot");

    // F3: the survey view, the demo survey's plan with its fingerprints and lamp 1's heatmap.
    focus(&["key", "--window", &window, "space"]);
    focus(&["key", "--window", &window, "F3"]);
    std::thread::sleep(Duration::from_secs(2));
    let survey = Shot::take(&display, &out.join("screenshot_survey.png"));
    let panels = [("plan", (300, 60, 890, 690)), ("survey panel", (905, 30, 1275, 690))];
    for (name, (x0, y0, x1, y1)) in panels {
        let ink = survey.ink_in(x0, y0, x1, y1);
        assert!(ink > 0.02, "the {name} looks empty ({:.1} % ink)", 100.0 * ink);
    }
    // The heatmap's ramp: many colours over the plan.
    assert!(survey.colours_in(300, 60, 890, 690) > 300, "no heatmap over the plan?");

    // F4, then W: the Localize view walks through the demo office, simulated, and follows the walk.
    focus(&["key", "--window", &window, "F4"]);
    std::thread::sleep(Duration::from_secs(1));
    focus(&["key", "--window", &window, "w"]);
    std::thread::sleep(Duration::from_secs(12));
    let localize = Shot::take(&display, &out.join("screenshot_localize.png"));
    let changed = survey.rgb.iter().zip(&localize.rgb).filter(|(a, b)| a != b).count() as f64 / survey.rgb.len() as f64;
    assert!(changed > 0.05, "F4 did not change the window ({:.1} % changed)", 100.0 * changed);
    let panels = [("floor plot", (300, 40, 940, 660)), ("localize panel", (955, 30, 1275, 660))];
    for (name, (x0, y0, x1, y1)) in panels {
        let ink = localize.ink_in(x0, y0, x1, y1);
        assert!(ink > 0.02, "the {name} looks empty ({:.1} % ink)", 100.0 * ink);
    }
    // M: from weighted kNN to GP Bayes, its models fit by a job, the particles a heatmap under the ellipse.
    focus(&["key", "--window", &window, "m"]);
    std::thread::sleep(Duration::from_secs(10));
    let bayes = Shot::take(&display, &out.join("screenshot_localize_bayes.png"));
    let changed = localize.rgb.iter().zip(&bayes.rgb).filter(|(a, b)| a != b).count() as f64 / bayes.rgb.len() as f64;
    assert!(changed > 0.01, "M did not change the window ({:.1} % changed)", 100.0 * changed);
    // F6, then G: the Light-field view fits the demo survey's models and draws the first lamp's light.
    focus(&["key", "--window", &window, "F6"]);
    std::thread::sleep(Duration::from_secs(1));
    focus(&["key", "--window", &window, "g"]);
    std::thread::sleep(Duration::from_secs(8));
    let light = Shot::take(&display, &out.join("screenshot_light.png"));
    assert!(light.colours_in(300, 60, 890, 690) > 100, "no field drawn over the plan?");
}

/// At a laptop's 1024x640 and a desktop's 1920x1080, in both themes: the live view with its rows, the status
/// bar and the beacon table all drawn on screen (nothing pushed off it), text in each; the frozen debugger
/// and the survey view too at 1024x640.
#[test]
fn the_window_fits_a_small_and_a_large_screen_in_both_themes() {
    for tool in ["Xvfb", "xwd", "convert", "xdotool"] {
        need(tool);
    }
    let out = out_dir();
    for ((w, h), theme) in
        [((1024, 640), "dark"), ((1024, 640), "light"), ((1920, 1080), "dark"), ((1920, 1080), "light")]
    {
        let home = scratch_dir(&format!("window-{w}x{h}-{theme}"));
        let (_xvfb, display) = start_xvfb_sized(&format!("{w}x{h}x24"));
        let _app = start_app_with(&display, &home, "app.log", &["--theme", theme]);
        let window = wait_for_window(&display, Duration::from_secs(30));
        // No window manager here: the window is made the screen's size, as a maximized one would be.
        let (ws, hs) = (w.to_string(), h.to_string());
        let (corner_x, corner_y) = ((w - 1).to_string(), (h - 1).to_string());
        let moves = [
            &["windowmove", &window, "0", "0"][..],
            &["windowsize", &window, &ws, &hs],
            // The pointer off the plot, so the picture has no crosshair.
            &["mousemove", &corner_x, &corner_y],
        ];
        for args in moves {
            let status = Command::new("xdotool").args(args).env("DISPLAY", &display).status().expect("xdotool");
            assert!(status.success(), "xdotool {args:?} failed");
        }
        std::thread::sleep(Duration::from_secs(5));
        let name = format!("screenshot_{w}x{h}_{theme}");
        let live = Shot::take(&display, &out.join(format!("{name}_live.png")));
        let app_log = std::fs::read_to_string(home.join("app.log")).unwrap_or_default();
        assert_eq!((live.width, live.height), (w, h));
        // The background's brightness says the theme.
        let [r, g, b] = live.pixel(w - 5, h / 2);
        let light = u32::from(r) + u32::from(g) + u32::from(b) > 3 * 128;
        assert_eq!(light, theme == "light", "{name}: background {:?}", [r, g, b]);
        // Top to bottom on screen: the plot, its rows and time axis, the beacon table, the status bar.
        let bands = [
            ("plot", (w / 3, 60, w - 10, h / 2)),
            ("beacon table", (w / 3, h - 110, w - 10, h - 45)),
            ("status bar", (0, h - 22, w, h)),
        ];
        for (part, (x0, y0, x1, y1)) in bands {
            let ink = live.ink_in(x0, y0, x1, y1);
            assert!(ink > 0.01, "{name}: the {part} looks empty ({:.1} % ink)\n{app_log}", 100.0 * ink);
        }
        if w == 1024 {
            let focus = |args: &[&str]| {
                let status = Command::new("xdotool").args(args).env("DISPLAY", &display).status().expect("xdotool");
                assert!(status.success(), "xdotool {args:?} failed");
            };
            focus(&["windowfocus", "--sync", &window]);
            focus(&["key", "--window", &window, "space"]);
            std::thread::sleep(Duration::from_secs(2));
            let frozen = Shot::take(&display, &out.join(format!("{name}_debugger.png")));
            assert!(frozen.ink_in(10, 300, w - 10, h - 120) > 0.01, "{name}: no frame list under the plot");
            focus(&["key", "--window", &window, "space"]);
            focus(&["key", "--window", &window, "F3"]);
            std::thread::sleep(Duration::from_secs(2));
            let survey = Shot::take(&display, &out.join(format!("{name}_survey.png")));
            assert!(survey.ink_in(10, 40, w / 2, h - 120) > 0.02, "{name}: the plan looks empty");
        }
    }
}

/// `--photo`: the Photos view opens on a simulated photo of two lamps, decoded, every step drawn: the photo
/// with its regions, the region enlarged and the intermediates in the top band, the curve under them, the
/// chips under it; at 1280x800 and at a laptop's 1024x640.
#[test]
fn the_photo_view_draws_a_photo_through_every_step() {
    for tool in ["Xvfb", "xwd", "convert", "xdotool"] {
        need(tool);
    }
    let home = scratch_dir("window-photos");
    let photo = home.join("two lamps.jpg");
    let made = Command::new(binary())
        .args(["simulate", "image", "-o"])
        .arg(&photo)
        .args(["--id", "0x1a2b,0x3c4d", "--radius-px", "430", "--seed", "3", "--clock-ppm", "5000,-8000"])
        .output()
        .expect("simulate image runs");
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let out = out_dir();
    for (w, h) in [(1280, 800), (1024, 640)] {
        let (_xvfb, display) = start_xvfb_sized(&format!("{w}x{h}x24"));
        let _app = start_app_with(&display, &home, "app.log", &["--photo", &photo.display().to_string()]);
        let window = wait_for_window(&display, Duration::from_secs(30));
        let (ws, hs) = (w.to_string(), h.to_string());
        let (corner_x, corner_y) = ((w - 1).to_string(), (h - 1).to_string());
        for args in [
            &["windowmove", &window, "0", "0"][..],
            &["windowsize", &window, &ws, &hs],
            &["mousemove", &corner_x, &corner_y],
        ] {
            let status = Command::new("xdotool").args(args).env("DISPLAY", &display).status().expect("xdotool");
            assert!(status.success(), "xdotool {args:?} failed");
        }
        std::thread::sleep(Duration::from_secs(6));
        let name =
            if w == 1280 { "screenshot_photos.png".to_owned() } else { format!("screenshot_{w}x{h}_dark_photos.png") };
        let shot = Shot::take(&display, &out.join(name));
        let app_log = std::fs::read_to_string(home.join("app.log")).unwrap_or_default();
        // The middle of the window, left of the side panel: the photo band, the curve, the chips.
        let (left, right) = if w == 1280 { (300, 850) } else { (10, 720) };
        let bands = [("photo band", (left, 35, right, 220)), ("curve", (left, 330, right, 440))];
        for (part, (x0, y0, x1, y1)) in bands {
            let ink = shot.ink_in(x0, y0, x1, y1);
            assert!(ink > 0.02, "{w}x{h}: the {part} looks empty ({:.1} % ink)\n{app_log}", 100.0 * ink);
        }
        // The stripes of the photo: many grays in the photo band.
        assert!(shot.colours_in(left, 35, right, 220) > 60, "{w}x{h}: no photo drawn?\n{app_log}");
        // The side panel names both lamps.
        assert!(shot.ink_in(w - 250, 300, w - 20, 380) > 0.01, "{w}x{h}: no regions listed");
    }
}

/// Starts the binary on `display` with its home in `home` (its journal of an unsaved survey goes to
/// `home/data/lumisurvey/`), its log to `log`.
fn start_app(display: &str, home: &Path, log: &str) -> Killed {
    start_app_with(display, home, log, &[])
}

/// [`start_app`] with more arguments after `--source simulated`.
fn start_app_with(display: &str, home: &Path, log: &str, args: &[&str]) -> Killed {
    let log = std::fs::File::create(home.join(log)).expect("a log file");
    let app = Command::new(binary())
        .args(["--source", "simulated"])
        .args(args)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .env("HOME", home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env_remove("LUMISURVEY_DATA_DIR")
        .env("RUST_LOG", "info")
        .current_dir(home)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("lumisurvey starts");
    Killed(app)
}

#[test]
fn the_app_killed_after_accepting_a_fingerprint_offers_it_back_on_the_next_start() {
    for tool in ["Xvfb", "xdotool"] {
        need(tool);
    }
    let home = scratch_dir("kill-home");
    let (_xvfb, display) = start_xvfb();
    let mut app = start_app(&display, &home, "first.log");
    let window = wait_for_window(&display, Duration::from_secs(30));
    let x = |args: &[&str]| {
        let status = Command::new("xdotool").args(args).env("DISPLAY", &display).status().expect("xdotool runs");
        assert!(status.success(), "xdotool {args:?} failed");
    };
    // Let the simulated beacon start, then: the survey view (F3), pick the spot on the plan (P, a click in
    // the middle of the plan), tag it (T: a 2 s dwell) and accept it (Enter). Keys and a click, as a surveyor.
    std::thread::sleep(Duration::from_secs(4));
    x(&["windowfocus", "--sync", &window]);
    x(&["key", "--window", &window, "F3"]);
    std::thread::sleep(Duration::from_secs(1));
    x(&["key", "--window", &window, "p"]);
    std::thread::sleep(Duration::from_millis(500));
    x(&["mousemove", "--window", &window, "600", "380", "click", "1"]);
    std::thread::sleep(Duration::from_millis(500));
    x(&["key", "--window", &window, "t"]);
    // Enter accepts once the dwell is over (before, it does nothing): once on time, once late for a busy machine.
    for wait_s in [4, 3] {
        std::thread::sleep(Duration::from_secs(wait_s));
        x(&["key", "--window", &window, "Return"]);
    }
    std::thread::sleep(Duration::from_secs(1));

    // Killed before any save: the journal on disk holds the demo survey and the accepted fingerprint.
    let _ = app.0.kill();
    let _ = app.0.wait();
    let journal = home.join("data").join("lumisurvey").join("untitled.ron.journal");
    let first_log = std::fs::read_to_string(home.join("first.log")).unwrap_or_default();
    let recovered = lumisurvey_core::survey::journal::read(&journal)
        .unwrap_or_else(|e| panic!("no journal after accepting ({e})\n{first_log}"));
    let (survey, applied) = lumisurvey_core::survey::journal::replay(&recovered, None).expect("an untitled base");
    assert_eq!((applied, recovered.edits.len()), (1, 1), "{first_log}");
    let tagged = survey.fingerprints.last().expect("a fingerprint");
    let demo = lumisurvey_core::survey::load(&lumisurvey_tests::workspace_root().join("surveys/demo.ron")).unwrap();
    assert_eq!(survey.fingerprints.len(), demo.fingerprints.len() + 1, "the demo's and the new one");
    let lamp_5 = tagged.heard.iter().find(|h| h.id.to_string() == "0x0105").expect("lamp 5 heard");
    assert!(lamp_5.frames_ok >= 100, "a 2 s dwell of 13.5 ms frames: {lamp_5:?}");
    assert!((0.0..=10.0).contains(&tagged.x_m) && (0.0..=8.0).contains(&tagged.y_m), "on the plan: {tagged:?}");

    // The next start offers it back.
    let _second = start_app(&display, &home, "second.log");
    wait_for_window(&display, Duration::from_secs(30));
    let start = Instant::now();
    let offered = loop {
        let log = std::fs::read_to_string(home.join("second.log")).unwrap_or_default();
        if log.contains("offering to recover 1 unsaved edits") || start.elapsed() > Duration::from_secs(10) {
            break log;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(offered.contains("offering to recover 1 unsaved edits"), "{offered}");
}
