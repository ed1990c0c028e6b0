//! The scene as SVG text: fixed two-decimal coordinates, byte-stable. Needs no font but
//! for the compliance legend's labels (`<text>`, monospace); each compliance dot carries its
//! vertex and value as a `<title>` (a tooltip in browsers).

use std::fmt::Write as _;

use super::scene::{INK, LABEL_PX};
use super::{scene, RenderError, View};
use crate::schedule::Schedule;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn f2(x: f64) -> String {
    let s = format!("{x:.2}");
    if s == "-0.00" {
        "0.00".into()
    } else {
        s
    }
}

/// The picture of a schedule as SVG.
///
/// # Errors
/// As [`scene`].
pub fn render_svg(s: &Schedule, view: &View) -> Result<String, RenderError> {
    let sc = scene(s, view)?;
    let (w, h) = (sc.width, sc.height);
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(out, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#);
    let _ = writeln!(out, "<title>{}</title>", esc(&sc.title));
    let _ = writeln!(out, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = writeln!(out, r#"<g fill="none" stroke-linecap="round">"#);
    for seg in &sc.segments {
        let [r, g, b] = seg.rgb;
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#{r:02x}{g:02x}{b:02x}" stroke-width="{}"/>"##,
            f2(seg.a[0]),
            f2(seg.a[1]),
            f2(seg.b[0]),
            f2(seg.b[1]),
            f2(seg.width)
        );
    }
    let _ = writeln!(out, "</g>");
    if !sc.dots.is_empty() {
        let [r, g, b] = INK;
        let _ = writeln!(out, r##"<g stroke="#{r:02x}{g:02x}{b:02x}" stroke-width="0.75">"##);
        for d in &sc.dots {
            let [r, g, b] = d.rgb;
            let _ = writeln!(
                out,
                r##"<circle cx="{}" cy="{}" r="{}" fill="#{r:02x}{g:02x}{b:02x}"><title>vertex {}: {} mm/N</title></circle>"##,
                f2(d.centre[0]),
                f2(d.centre[1]),
                f2(d.radius),
                d.vertex,
                d.compliance_mm_per_n
            );
        }
        let _ = writeln!(out, "</g>");
    }
    if !sc.labels.is_empty() {
        let [r, g, b] = INK;
        // The font size that makes a monospace cap about LABEL_PX high and as wide.
        let _ = writeln!(out, r##"<g font-family="monospace" font-size="{}" fill="#{r:02x}{g:02x}{b:02x}">"##, f2(LABEL_PX * 1.3));
        for l in &sc.labels {
            let _ = writeln!(out, r#"<text x="{}" y="{}">{}</text>"#, f2(l.at[0]), f2(l.at[1] + LABEL_PX), esc(&l.text));
        }
        let _ = writeln!(out, "</g>");
    }
    let _ = writeln!(out, "</svg>");
    Ok(out)
}
