//! The README's pictures of the bundled example (the quad bunny at 80 mm, as
//! `cargo run --release -- plan` plans it), made again on every test run and compared with
//! the committed ones in docs/pictures/, so that they cannot go stale:
//! - `order.png`: the print order (the paper's Figure 10), `wireplan render`;
//! - `levels.png`: the peeling levels (Figure 6), `wireplan render --levels`;
//! - `preview.png`: a frame of the HTML preview (`wireplan render --html`) part-way through
//!   the print, screenshot by headless Chromium (see `WIREPLAN_SKIP_CHROMIUM`);
//! - `wireprint.png`: wireplan's plan and the WirePrint-style baseline of `wireplan compare`
//!   (slices and zigzags for a vertical nozzle, Figure 12) side by side, each in print order.
//!
//! The tiny-skia pictures must come out the same pixel for pixel (within a rounding of
//! the anti-aliasing); Chromium's frame within a tolerance (its text and anti-aliasing
//! may move by a pixel between versions). Every picture is a PNG under 200 KB.
//! `tools/pictures.sh` (`WIREPLAN_WRITE_PICTURES=1`) writes them into docs/pictures/; the
//! README shows all four near its top, after the two opening commands.

use std::path::{Path, PathBuf};
use std::process::Command;

use wireplan::compare::{compare, CompareOptions};
use wireplan::output::render::{render_png, Colouring, View};
use wireplan::pipeline::{self, Input, LoadOptions};
use wireplan::{Schedule, Status};

const MAX_BYTES: usize = 200 * 1024;

fn committed_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/pictures")
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pictures");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Whether this run writes the pictures into docs/pictures/ (tools/pictures.sh) instead
/// of comparing with them.
fn writing() -> bool {
    match std::env::var("WIREPLAN_WRITE_PICTURES").as_deref() {
        Err(_) => false,
        Ok("1") => true,
        Ok(v) => panic!("WIREPLAN_WRITE_PICTURES={v:?}: either unset (compare) or 1 (write)"),
    }
}

fn wireplan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wireplan"))
}

fn run(cmd: &mut Command) {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{cmd:?} failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// The bundled example's plan as `wireplan plan` (no input) writes it, in a folder of its
/// own for each test (`tag`), since the tests run at once.
fn bundled_plan(tag: &str) -> PathBuf {
    let dir = tmp(&format!("bundled-{tag}"));
    std::fs::create_dir_all(&dir).unwrap();
    let plan = dir.join("plan.json");
    run(wireplan().current_dir(&dir).args(["plan", "-q", "-o"]).arg(&plan));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    assert_eq!(s["status"], "complete");
    assert_eq!(s["source"], "bundled:bunny_quad_im60.obj");
    plan
}

fn decode(bytes: &[u8]) -> tiny_skia::Pixmap {
    tiny_skia::Pixmap::decode_png(bytes).unwrap_or_else(|e| panic!("not a PNG: {e}"))
}

/// The fraction of pixels whose colour differs by more than `by` in some channel.
fn differing(a: &tiny_skia::Pixmap, b: &tiny_skia::Pixmap, by: u8) -> f64 {
    assert_eq!((a.width(), a.height()), (b.width(), b.height()), "the picture's size changed");
    let n = a.pixels().iter().zip(b.pixels()).filter(|(p, q)| {
        let (p, q) = (p.demultiply(), q.demultiply());
        [p.red().abs_diff(q.red()), p.green().abs_diff(q.green()), p.blue().abs_diff(q.blue()), p.alpha().abs_diff(q.alpha())].into_iter().max().unwrap() > by
    });
    n.count() as f64 / a.pixels().len() as f64
}

/// Not blank: the red channel varies.
fn assert_not_blank(name: &str, p: &tiny_skia::Pixmap) {
    let px: Vec<f64> = p.pixels().iter().map(|c| c.demultiply().red() as f64).collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64;
    assert!(var > 100.0, "{name} is blank (variance {var})");
}

/// Writes the picture into docs/pictures/ (when writing) or compares it with the
/// committed one: at most `max_share` of the pixels may differ by more than `by`.
fn settle(name: &str, bytes: &[u8], by: u8, max_share: f64) {
    assert!(bytes.len() < MAX_BYTES, "{name} is {} bytes, over 200 KB", bytes.len());
    let fresh = decode(bytes);
    assert_not_blank(name, &fresh);
    let path = committed_dir().join(name);
    if writing() {
        std::fs::create_dir_all(committed_dir()).unwrap();
        std::fs::write(&path, bytes).unwrap();
        return;
    }
    let old = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e} (tools/pictures.sh writes it)", path.display()));
    assert!(old.len() < MAX_BYTES, "{} is over 200 KB", path.display());
    let share = differing(&fresh, &decode(&old), by);
    let again = tmp(name);
    std::fs::write(&again, bytes).unwrap();
    assert!(share <= max_share, "{name}: {:.3}% of the pixels differ from {} by more than {by} (at most {:.3}%): the picture is stale; the new one is {}, tools/pictures.sh rewrites them", 100.0 * share, path.display(), 100.0 * max_share, again.display());
}

#[test]
fn order_and_levels_pictures_are_current() {
    let plan = bundled_plan("order");
    for (name, levels) in [("order.png", false), ("levels.png", true)] {
        let out = tmp(&format!("new-{name}"));
        let mut cmd = wireplan();
        cmd.arg("render").arg(&plan).args(["--size", "640x480", "-o"]).arg(&out);
        if levels {
            cmd.arg("--levels");
        }
        run(&mut cmd);
        let bytes = std::fs::read(&out).unwrap();
        let p = decode(&bytes);
        assert_eq!((p.width(), p.height()), (640, 480));
        // Figure 10 is greys only; Figure 6 is viridis (some pixels clearly coloured).
        let coloured = p.pixels().iter().filter(|c| {
            let c = c.demultiply();
            c.red().max(c.green()).max(c.blue()) - c.red().min(c.green()).min(c.blue()) > 40
        });
        let coloured = coloured.count();
        if levels {
            assert!(coloured > 2000, "{name}: {coloured} coloured pixels");
        } else {
            assert_eq!(coloured, 0, "{name}: the order is drawn in greys");
        }
        settle(name, &bytes, 2, 0.001);
    }
}

#[test]
fn wireprint_comparison_picture_is_current() {
    let loaded = pipeline::load(Input::Bundled, &LoadOptions::default()).unwrap();
    let printer = LoadOptions::default().printer;
    let c = compare(&loaded.mesh, &printer, None, &CompareOptions::default()).unwrap();
    let row = |m: &str| c.row(m).unwrap_or_else(|| panic!("no {m} row"));
    let (ours, theirs): (&Schedule, &Schedule) = (row("wireplan").schedule.as_ref().unwrap(), row("wireprint-style").schedule.as_ref().unwrap());
    assert_eq!(ours.status, Status::Complete);
    assert!(ours.unprinted.is_empty() && !theirs.steps.is_empty());
    // Side by side, each 300 × 400 in print order from the same camera, a white gap between.
    let view = View { width: 300, height: 400, colouring: Colouring::Order, ..View::default() };
    let gap = 16;
    let mut sheet = tiny_skia::Pixmap::new(2 * view.width + gap, view.height).unwrap();
    sheet.fill(tiny_skia::Color::WHITE);
    for (i, s) in [ours, theirs].into_iter().enumerate() {
        let p = decode(&render_png(s, &view).unwrap());
        assert_not_blank(&format!("wireprint.png's half {i}"), &p);
        sheet.draw_pixmap((i as u32 * (view.width + gap)) as i32, 0, p.as_ref(), &tiny_skia::PixmapPaint::default(), tiny_skia::Transform::identity(), None);
    }
    // Both halves hold a drawing: dark pixels left and right of the gap.
    let dark_in = |x0: u32, x1: u32| (0..sheet.height()).flat_map(|y| (x0..x1).map(move |x| (x, y))).filter(|&(x, y)| sheet.pixel(x, y).unwrap().demultiply().red() < 80).count();
    let (l, r) = (dark_in(0, view.width), dark_in(view.width + gap, sheet.width()));
    assert!(l > 500 && r > 500, "dark pixels: left {l}, right {r}");
    assert_eq!(dark_in(view.width, view.width + gap), 0, "the gap is white");
    settle("wireprint.png", &sheet.encode_png().unwrap(), 2, 0.001);
}

#[test]
fn preview_frame_picture_is_current() {
    if crate::common::skip("WIREPLAN_SKIP_CHROMIUM", "the HTML preview frame in headless Chromium") {
        return;
    }
    let browser = std::env::var("WIREPLAN_CHROMIUM").unwrap_or_else(|_| "chromium".into());
    let plan = bundled_plan("preview");
    let page = tmp("preview.html");
    run(wireplan().arg("render").arg(&plan).arg("--html").arg(&page));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
    let total = s["steps"].as_array().unwrap().len();
    // Two thirds through the print: printed strands dark, those to come light, the current
    // strand orange with the nozzle. Of the twenty steps from there, the one whose strand
    // spans most across the platform, so that it is not seen end-on (the camera is 20°
    // above the platform).
    let xy = |k: usize| {
        let st = &s["steps"][k];
        let v = |i: &serde_json::Value| s["vertices"][i.as_u64().unwrap() as usize].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<f64>>();
        let (a, b) = (v(&st["from"]), v(&st["to"]));
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    let step = (2 * total / 3..(2 * total / 3 + 20).min(total)).fold(2 * total / 3, |best, k| if xy(k) > xy(best) { k } else { best });
    let shot = tmp("new-preview.png");
    let _ = std::fs::remove_file(&shot);
    let profile = tmp("chromium-profile");
    let out = Command::new(&browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars", "--window-size=640,480"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}?step={step}", page.display()))
        .output()
        .unwrap_or_else(|e| panic!("{browser}: {e} (apt-get install chromium, or WIREPLAN_SKIP_CHROMIUM=1)"));
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    let raw = std::fs::read(&shot).unwrap();
    // Chromium's PNG is large and not byte-stable; the same pixels, re-encoded by tiny-skia.
    let p = decode(&raw);
    assert_eq!((p.width(), p.height()), (640, 480));
    let orange = p.pixels().iter().filter(|c| {
        let c = c.demultiply();
        c.red() > 220 && (90..=160).contains(&c.green()) && c.blue() < 60
    });
    assert!(orange.count() > 20, "no current strand in the frame");
    settle("preview.png", &p.encode_png().unwrap(), 32, 0.02);
}

#[test]
fn readme_shows_the_pictures_after_the_opening_commands() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    // The two opening commands come first, in the first code block.
    let block_end = readme.find("```sh\n").and_then(|a| readme[a + 6..].find("```\n").map(|b| a + 6 + b)).expect("the opening code block");
    assert!(readme[..block_end].contains("cargo run --release -- plan") && readme[..block_end].contains("bash .ci/run"));
    let shown: Vec<&str> = readme.match_indices("](docs/pictures/").map(|(i, _)| {
        let rest = &readme[i + 2..];
        &rest[..rest.find(')').unwrap()]
    }).collect();
    for name in ["order.png", "levels.png", "preview.png", "wireprint.png"] {
        let rel = format!("docs/pictures/{name}");
        assert!(shown.contains(&rel.as_str()), "README does not show {rel}");
        let at = readme.find(&format!("]({rel})")).unwrap();
        assert!(at > block_end && at < readme.find("\n## ").unwrap(), "{rel} is not near the top, after the opening commands");
        assert!(Path::new(env!("CARGO_MANIFEST_DIR")).join(&rel).is_file(), "{rel} is not in the repository");
    }
}
