//! The scene rasterised with tiny-skia (anti-aliased, round caps) and encoded as PNG.

use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, Stroke, Transform};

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
    pixmap.encode_png().map_err(|e| RenderError::Encode(e.to_string()))
}
