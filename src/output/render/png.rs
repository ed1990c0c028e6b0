//! The scene rasterised with tiny-skia (anti-aliased, round caps, dots as filled circles
//! with an outline) and encoded as PNG; the legend's labels in the public-domain 8×8
//! bitmap font of `font8x8`, one pixel per bit, not anti-aliased.

use tiny_skia::{Color, FillRule, LineCap, Paint, PathBuilder, Pixmap, PremultipliedColorU8, Stroke, Transform};

use super::scene::{Label, INK};
use super::{scene, RenderError, View};
use crate::schedule::Schedule;

/// The picture of a schedule as PNG bytes, the same scene as [`super::render_svg`].
///
/// # Errors
/// As [`scene`]; the encoder failing.
pub fn render_png(s: &Schedule, view: &View) -> Result<Vec<u8>, RenderError> {
    let sc = scene(s, view)?;
    let mut pixmap = Pixmap::new(sc.width, sc.height).ok_or(RenderError::Size { width: sc.width, height: sc.height })?;
    pixmap.fill(Color::WHITE);
    for seg in &sc.segments {
        let mut pb = PathBuilder::new();
        pb.move_to(seg.a[0] as f32, seg.a[1] as f32);
        pb.line_to(seg.b[0] as f32, seg.b[1] as f32);
        // A zero-length segment makes no path; a round cap would be a dot, so skip it.
        let Some(path) = pb.finish() else { continue };
        let mut paint = Paint::default();
        let [r, g, b] = seg.rgb;
        paint.set_color_rgba8(r, g, b, 255);
        paint.anti_alias = true;
        let stroke = Stroke { width: seg.width as f32, line_cap: LineCap::Round, ..Stroke::default() };
        pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
    for d in &sc.dots {
        let Some(path) = PathBuilder::from_circle(d.centre[0] as f32, d.centre[1] as f32, d.radius as f32) else { continue };
        let mut paint = Paint { anti_alias: true, ..Paint::default() };
        let [r, g, b] = d.rgb;
        paint.set_color_rgba8(r, g, b, 255);
        pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
        let [r, g, b] = INK;
        paint.set_color_rgba8(r, g, b, 255);
        pixmap.stroke_path(&path, &paint, &Stroke { width: 0.75, ..Stroke::default() }, Transform::identity(), None);
    }
    for l in &sc.labels {
        draw_label(&mut pixmap, l);
    }
    pixmap.encode_png().map_err(|e| RenderError::Encode(e.to_string()))
}

/// Sets the pixels of a label's glyphs (ASCII; others as `?`), clipped to the picture.
fn draw_label(pixmap: &mut Pixmap, l: &Label) {
    let (w, h) = (i64::from(pixmap.width()), i64::from(pixmap.height()));
    let [r, g, b] = INK;
    let Some(ink) = PremultipliedColorU8::from_rgba(r, g, b, 255) else { return };
    let (x0, y0) = (l.at[0].round() as i64, l.at[1].round() as i64);
    let pixels = pixmap.pixels_mut();
    for (i, ch) in l.text.chars().enumerate() {
        let code = if ch.is_ascii() { ch as usize } else { '?' as usize };
        for (row, bits) in font8x8::legacy::BASIC_LEGACY[code].iter().enumerate() {
            for col in 0..8 {
                // Bit 0 is the leftmost pixel.
                if bits >> col & 1 == 0 {
                    continue;
                }
                let (x, y) = (x0 + 8 * i as i64 + col, y0 + row as i64);
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    pixels[(y * w + x) as usize] = ink;
                }
            }
        }
    }
}
