//! The scene shared by the SVG and PNG renderers: every edge projected orthographically
//! for a camera at an azimuth and elevation, coloured by print order or peeling level,
//! sorted far to near (painter's order); with `Colouring::Compliance` the edges thin in
//! print-order grey and a dot on every touched node in its touch compliance's colour, and
//! the legend's labels. Computes geometry, colours and text only.

use glam::DVec3;

use super::compliance::{compliance_rgb, node_compliance};
use super::RenderError;
use crate::schedule::Schedule;

/// How edges are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Colouring {
    /// Grey from light (first printed) to black (last), strip boundaries thick.
    #[default]
    Order,
    /// The peeling level of each edge as a colour map.
    Levels,
    /// Edges thin in print-order grey; each touched node a dot coloured by its touch
    /// compliance (`super::compliance`). Needs the schedule's `stiffness`.
    Compliance,
}

/// Camera and picture size.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Camera azimuth about +z from +x, degrees.
    pub azimuth_deg: f64,
    /// Camera elevation above the platform plane, degrees.
    pub elevation_deg: f64,
    /// Picture width, pixels.
    pub width: u32,
    /// Picture height, pixels.
    pub height: u32,
    /// Edge colours.
    pub colouring: Colouring,
}

impl Default for View {
    fn default() -> View {
        View { azimuth_deg: 30.0, elevation_deg: 20.0, width: 800, height: 600, colouring: Colouring::Order }
    }
}

/// One stroked line of the picture, in pixels (y down).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start point.
    pub a: [f64; 2],
    /// End point.
    pub b: [f64; 2],
    /// Colour.
    pub rgb: [u8; 3],
    /// Stroke width, pixels.
    pub width: f64,
}

/// A filled disc with a dark outline: a node and its touch compliance.
#[derive(Debug, Clone, PartialEq)]
pub struct Dot {
    /// Centre, pixels.
    pub centre: [f64; 2],
    /// Radius, pixels.
    pub radius: f64,
    /// Fill colour.
    pub rgb: [u8; 3],
    /// The vertex drawn.
    pub vertex: usize,
    /// Its touch compliance, mm/N.
    pub compliance_mm_per_n: f64,
}

/// A line of legend text, ASCII, left-aligned, `at` its top-left corner.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// Top-left corner, pixels.
    pub at: [f64; 2],
    /// The text.
    pub text: String,
}

/// Height of a label's line, pixels (the PNG's 8×8 font, the SVG's font size).
pub const LABEL_PX: f64 = 8.0;
/// Colour of outlines and labels.
pub const INK: [u8; 3] = [51, 51, 51];

/// Everything to draw, in drawing order: segments, dots, labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Picture width, pixels.
    pub width: u32,
    /// Picture height, pixels.
    pub height: u32,
    /// A one-line description (the SVG title).
    pub title: String,
    /// The edges, far to near, then the legend.
    pub segments: Vec<Segment>,
    /// The nodes, far to near (ties by vertex index): only with `Colouring::Compliance`.
    pub dots: Vec<Dot>,
    /// The legend's text: only with `Colouring::Compliance`.
    pub labels: Vec<Label>,
}

/// Colour of unprinted edges.
pub const RED: [u8; 3] = [214, 39, 40];
const THIN: f64 = 1.25;
const THICK: f64 = 3.0;
const MARGIN: f64 = 24.0;

/// Matplotlib's viridis at nine stops.
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The colour map at `t` in [0, 1].
pub fn viridis(t: f64) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

/// Grey for the `i`-th of `n` printed steps: light first, black last.
pub fn order_grey(i: usize, n: usize) -> [u8; 3] {
    let t = if n > 1 { i as f64 / (n - 1) as f64 } else { 1.0 };
    let g = (215.0 * (1.0 - t)).round() as u8;
    [g, g, g]
}

/// Grey for the `i`-th of `n` printed steps under the compliance dots: lighter than
/// [`order_grey`], from 225 (first) to 120 (last), so that the dots stand out.
pub fn faint_grey(i: usize, n: usize) -> [u8; 3] {
    let t = if n > 1 { i as f64 / (n - 1) as f64 } else { 1.0 };
    let g = (225.0 - 105.0 * t).round() as u8;
    [g, g, g]
}

/// Radius of a compliance dot, pixels.
const DOT_RADIUS: f64 = 3.5;

/// Projects and colours a schedule.
///
/// # Errors
/// A picture size outside 16–8192 pixels, non-finite angles, an invalid schedule;
/// with `Colouring::Compliance`, a schedule without `stiffness` or with figures that do not
/// fit its steps ([`node_compliance`]).
pub fn scene(s: &Schedule, view: &View) -> Result<Scene, RenderError> {
    let (w, h) = (view.width, view.height);
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(RenderError::Size { width: w, height: h });
    }
    if !view.azimuth_deg.is_finite() || !view.elevation_deg.is_finite() {
        return Err(RenderError::Camera);
    }
    s.validate()?;
    let nodes = match view.colouring {
        Colouring::Compliance => Some(node_compliance(s)?),
        _ => None,
    };
    let (az, el) = (view.azimuth_deg.to_radians(), view.elevation_deg.to_radians());
    let towards_camera = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let right = DVec3::new(-az.sin(), az.cos(), 0.0);
    let up = towards_camera.cross(right);
    let proj: Vec<(f64, f64, f64)> = s.vertices.iter().map(|v| {
        let p = DVec3::from(*v);
        (p.dot(right), p.dot(up), p.dot(towards_camera))
    }).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &[a, b] in &s.edges {
        for v in [a, b] {
            let (x, y, _) = proj[v];
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
    }
    if s.edges.is_empty() {
        (lo, hi) = ([-1.0; 2], [1.0; 2]);
    }
    let span = [(hi[0] - lo[0]).max(1e-9), (hi[1] - lo[1]).max(1e-9)];
    let legend_room = 28.0;
    let scale = ((w as f64 - 2.0 * MARGIN) / span[0]).min((h as f64 - 2.0 * MARGIN - legend_room) / span[1]).max(1e-9);
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let (cx, cy) = (w as f64 / 2.0, (h as f64 - legend_room) / 2.0);
    let px = |v: usize| {
        let (x, y, _) = proj[v];
        [cx + (x - centre[0]) * scale, cy - (y - centre[1]) * scale]
    };

    let n = s.steps.len();
    let mut step_of: Vec<Option<usize>> = vec![None; s.edges.len()];
    for (i, st) in s.steps.iter().enumerate() {
        step_of[st.edge].get_or_insert(i);
    }
    let levels = crate::plan::peel_levels(s);
    let max_level = levels.iter().flatten().copied().max().unwrap_or(0);
    let boundary = |i: usize| {
        let strip = s.steps[i].strip;
        (i > 0 && s.steps[i - 1].strip != strip) || (i + 1 < n && s.steps[i + 1].strip != strip)
    };
    let mut edges: Vec<(f64, usize, Segment)> = Vec::with_capacity(s.edges.len());
    for (k, &[a, b]) in s.edges.iter().enumerate() {
        let (rgb, width) = match (view.colouring, step_of[k]) {
            (_, None) => (RED, THIN * 1.6),
            (Colouring::Order, Some(i)) => (order_grey(i, n), if boundary(i) { THICK } else { THIN }),
            (Colouring::Compliance, Some(i)) => (faint_grey(i, n), THIN),
            (Colouring::Levels, Some(_)) => match levels.get(k).copied().flatten() {
                Some(l) => (viridis(if max_level > 0 { l as f64 / max_level as f64 } else { 0.0 }), THIN * 1.6),
                None => ([150, 150, 150], THIN),
            },
        };
        let depth = (proj[a].2 + proj[b].2) / 2.0;
        edges.push((depth, k, Segment { a: px(a), b: px(b), rgb, width }));
    }
    // Far first; ties by edge index so the order is deterministic.
    edges.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut segments: Vec<Segment> = edges.into_iter().map(|(_, _, seg)| seg).collect();
    let mut dots: Vec<(f64, Dot)> = Vec::new();
    if let Some(nc) = &nodes {
        for (v, c) in nc.per_vertex.iter().enumerate() {
            if let Some(c) = *c {
                dots.push((proj[v].2, Dot { centre: px(v), radius: DOT_RADIUS, rgb: nc.rgb(c), vertex: v, compliance_mm_per_n: c }));
            }
        }
    }
    dots.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.vertex.cmp(&y.1.vertex)));
    let dots: Vec<Dot> = dots.into_iter().map(|(_, d)| d).collect();
    // Legend: a ramp along the bottom left, early/low on the left.
    let stops = 24;
    let (x0, y0, len) = (MARGIN, h as f64 - MARGIN / 2.0 - 6.0, (w as f64 / 3.0).min(240.0));
    for j in 0..stops {
        let t = j as f64 / (stops - 1) as f64;
        let rgb = match view.colouring {
            Colouring::Order => order_grey(j, stops),
            Colouring::Levels => viridis(t),
            Colouring::Compliance => compliance_rgb(t),
        };
        let xa = x0 + len * j as f64 / stops as f64;
        segments.push(Segment { a: [xa, y0], b: [xa + len / stops as f64, y0], rgb, width: 8.0 });
    }
    let mut labels = Vec::new();
    let what = match (view.colouring, &nodes) {
        (Colouring::Compliance, Some(nc)) => {
            let top = nc.top_label();
            let above = y0 - 4.0 - 4.0 - LABEL_PX;
            labels.push(Label { at: [x0, above], text: "0 mm/N".into() });
            labels.push(Label { at: [(x0 + len - LABEL_PX * top.len() as f64).max(x0 + LABEL_PX * 7.0), above], text: top.clone() });
            labels.push(Label { at: [x0 + len + 10.0, y0 - LABEL_PX / 2.0], text: "node touch compliance: blue stiff, red floppy (linear)".into() });
            format!("touch compliance of {} nodes (largest start/end compliance of the steps touching each; linear, blue 0 mm/N to red {top})", dots.len())
        }
        (Colouring::Levels, _) => "peeling levels (viridis, level 0 dark)".into(),
        _ => "print order (light first, black last; strip boundaries thick)".into(),
    };
    let name = s.source.as_deref().unwrap_or("schedule");
    let title = format!("wireplan {}: {what}; {} of {} edges printed, {}, unprinted in red", name, n, s.edges.len(), s.status);
    Ok(Scene { width: w, height: h, title, segments, dots, labels })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::printer::Printer;
    use crate::schedule::{PlatformAngles, Status, Step};

    #[test]
    fn painter_order_is_far_to_near_and_colours_follow_the_order() {
        // Two parallel edges, one at y = -10 (nearer a camera at azimuth 270°), one at y = +10.
        let mut s = Schedule::new(Status::Complete, Printer::default(), vec![[0.0, -10.0, 0.0], [10.0, -10.0, 0.0], [0.0, 10.0, 0.0], [10.0, 10.0, 0.0]], vec![[0, 1], [2, 3]], vec![]);
        for (k, [a, b]) in [[0, 1], [2, 3]].into_iter().enumerate() {
            s.steps.push(Step { edge: k, from: a, to: b, orientation: [0.0, 0.0, 1.0], strip: k, platform: PlatformAngles::default() });
        }
        let view = View { azimuth_deg: 270.0, elevation_deg: 10.0, ..View::default() };
        let sc = scene(&s, &view).unwrap();
        // Edge 1 (far, printed last: black) first, edge 0 (near, printed first: light) second.
        assert_eq!(sc.segments[0].rgb, [0, 0, 0]);
        assert_eq!(sc.segments[1].rgb, [215, 215, 215]);
        let sc = scene(&s, &View { azimuth_deg: 90.0, ..view }).unwrap();
        assert_eq!(sc.segments[0].rgb, [215, 215, 215]);
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert!(scene(&s, &View { azimuth_deg: f64::NAN, ..View::default() }).is_err());
    }
}
