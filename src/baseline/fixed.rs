//! On-the-Fly-Print-style fixed order (after Peng et al. 2016, as the paper describes
//! it: alternating vertical sticks and horizontal rings, layer by layer). Vertices are
//! sorted into height bands; per band, first the "vertical" edges that rise into it from a
//! lower band (drawn upwards), then the "horizontal" edges with both ends in it, each group
//! going around the z axis by the azimuth of the edge's midpoint. The order is fixed
//! before any collision is looked at; at each turn the executor ([`super::execute`]) picks
//! a free orientation by sampling D, and an edge it cannot reach is left unprinted. Does
//! no look-ahead and no reordering beyond the executor's one retry of unsupported edges.

use crate::collide::CollisionGraph;
use crate::mesh::WireMesh;
use crate::printer::{Orientations, Printer};
use crate::schedule::Schedule;

use super::{execute, Turn};

/// The band height used when none is given: the median edge length (so that a typical
/// edge spans at most about one band).
pub fn default_band_mm(mesh: &WireMesh) -> f64 {
    let mut len: Vec<f64> = (0..mesh.edges().len())
        .map(|e| {
            let (p, q) = mesh.segment(e);
            p.distance(q)
        })
        .collect();
    len.sort_by(f64::total_cmp);
    let m = len.get(len.len() / 2).copied().unwrap_or(1.0);
    if m.is_finite() && m > 0.0 {
        m
    } else {
        1.0
    }
}

/// The fixed order with bands of `band_mm` (module docs). A band height that is not a
/// positive number falls back to [`default_band_mm`].
pub fn order(mesh: &WireMesh, band_mm: f64) -> Vec<Turn> {
    let band_mm = if band_mm.is_finite() && band_mm > 0.0 { band_mm } else { default_band_mm(mesh) };
    let band = |z: f64| (z.max(0.0) / band_mm).floor().min(1e9) as i64;
    // (band, group: 0 vertical / 1 horizontal, azimuth, index) per edge.
    let mut keyed: Vec<(i64, u8, f64, usize, Turn)> = (0..mesh.edges().len())
        .map(|e| {
            let [a, b] = mesh.edges()[e];
            let (pa, pb) = (mesh.vertices()[a], mesh.vertices()[b]);
            let (ba, bb) = (band(pa.z), band(pb.z));
            let m = (pa + pb) * 0.5;
            let azimuth = m.y.atan2(m.x);
            if ba == bb {
                (ba, 1, azimuth, e, Turn::any(e))
            } else {
                let low = if ba < bb { a } else { b };
                (ba.max(bb), 0, azimuth, e, Turn { edge: e, from: Some(low) })
            }
        })
        .collect();
    keyed.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.total_cmp(&y.2)).then(x.3.cmp(&y.3)));
    keyed.into_iter().map(|k| k.4).collect()
}

/// The fixed-order baseline's schedule with bands of `band_mm` (`None`: [`default_band_mm`]).
pub fn fixed(mesh: &WireMesh, printer: &Printer, dirs: &Orientations, graph: &CollisionGraph, band_mm: Option<f64>) -> Schedule {
    let band = band_mm.unwrap_or_else(|| default_band_mm(mesh));
    let mut s = execute(mesh, printer, dirs, graph, &order(mesh, band), "fixed");
    s.stats.band_mm = Some((band * 1000.0).round() / 1000.0);
    s
}
