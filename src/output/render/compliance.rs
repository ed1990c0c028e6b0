//! The nodes' touch compliance for the pictures and the preview: each touched vertex's
//! value from the schedule's `stiffness.per_step`, the linear scale clamped at the plan's
//! p95, and the stiff-blue to floppy-red colour ramp. Reads the figures; computes no
//! stiffness (that is `crate::stiffness`) and draws nothing.

use super::RenderError;
use crate::schedule::Schedule;

/// The ramp, stiff (0) to floppy (1): ColorBrewer's five-class RdYlBu, reversed, blue to
/// red, interpolated linearly in RGB.
pub const COMPLIANCE_RAMP: [[u8; 3]; 5] = [[44, 123, 182], [171, 217, 233], [255, 255, 191], [253, 174, 97], [215, 25, 28]];

/// The ramp's colour at `t` in [0, 1] (clamped). The preview's script computes the same
/// colour with the same arithmetic.
pub fn compliance_rgb(t: f64) -> [u8; 3] {
    let n = COMPLIANCE_RAMP.len() - 1;
    let x = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * n as f64;
    let i = (x.floor() as usize).min(n - 1);
    let f = x - i as f64;
    let (a, b) = (COMPLIANCE_RAMP[i], COMPLIANCE_RAMP[i + 1]);
    [0, 1, 2].map(|c| (f64::from(a[c]) + (f64::from(b[c]) - f64::from(a[c])) * f).round() as u8)
}

/// The touch compliance of every vertex and the scale of the ramp.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeCompliance {
    /// Per vertex: the largest non-null compliance of the steps touching it (a step's start
    /// compliance at its `from`, its end compliance at its `to`), mm/N; `None` for a vertex
    /// no step touches (a strand continued through it, never pressed).
    pub per_vertex: Vec<Option<f64>>,
    /// The value the ramp reaches red at, mm/N: the p95 touch compliance of `per_step`
    /// (nearest rank over every non-null value), or the largest value when that p95 is 0;
    /// 0 when every touch is 0 (everything stiff blue).
    pub clamp_mm_per_n: f64,
    /// Whether `clamp_mm_per_n` is the p95 (else the largest value).
    pub clamp_is_p95: bool,
}

impl NodeCompliance {
    /// Where the ramp puts `c` mm/N: c / clamp, clamped to [0, 1]; 0 when the clamp is 0.
    pub fn ramp_position(&self, c: f64) -> f64 {
        if self.clamp_mm_per_n > 0.0 {
            (c / self.clamp_mm_per_n).min(1.0)
        } else {
            0.0
        }
    }

    /// The legend's name of the ramp's red end: `>=X mm/N (p95)`, or `X mm/N (max)`.
    pub fn top_label(&self) -> String {
        if self.clamp_is_p95 {
            format!(">={} mm/N (p95)", format_compliance(self.clamp_mm_per_n))
        } else {
            format!("{} mm/N (max)", format_compliance(self.clamp_mm_per_n))
        }
    }

    /// The colour of `c` mm/N.
    pub fn rgb(&self, c: f64) -> [u8; 3] {
        compliance_rgb(self.ramp_position(c))
    }
}

/// The nodes' compliance of a schedule that carries `stiffness`.
///
/// # Errors
/// [`RenderError::NoStiffness`] without `stiffness`; [`RenderError::Stiffness`] when
/// `per_step` does not have one entry per step or holds a negative or non-finite compliance.
pub fn node_compliance(s: &Schedule) -> Result<NodeCompliance, RenderError> {
    let st = s.stiffness.as_ref().ok_or(RenderError::NoStiffness)?;
    if st.per_step.len() != s.steps.len() {
        return Err(RenderError::Stiffness(format!("stiffness.per_step has {} entries for {} steps", st.per_step.len(), s.steps.len())));
    }
    let mut per_vertex: Vec<Option<f64>> = vec![None; s.vertices.len()];
    for (k, (step, p)) in s.steps.iter().zip(&st.per_step).enumerate() {
        for (what, v, c) in [("start", step.from, p.start_compliance_mm_per_n), ("end", step.to, p.end_compliance_mm_per_n)] {
            let Some(c) = c else { continue };
            if !(c.is_finite() && c >= 0.0) {
                return Err(RenderError::Stiffness(format!("stiffness.per_step[{k}].{what}_compliance_mm_per_n is {c}, not a compliance (finite, at least 0)")));
            }
            let slot = per_vertex.get_mut(v).ok_or_else(|| RenderError::Stiffness(format!("step {k} names vertex {v} of {}", s.vertices.len())))?;
            *slot = Some(slot.map_or(c, |old: f64| old.max(c)));
        }
    }
    let p95 = crate::stiffness::summarise(st.material, st.per_step.clone()).p95_touch_compliance_mm_per_n.unwrap_or(0.0);
    let largest = per_vertex.iter().flatten().copied().fold(0.0, f64::max);
    let (clamp_mm_per_n, clamp_is_p95) = if p95 > 0.0 { (p95, true) } else { (largest, false) };
    Ok(NodeCompliance { per_vertex, clamp_mm_per_n, clamp_is_p95 })
}

/// A compliance for a legend: three significant digits, plain decimals.
pub fn format_compliance(c: f64) -> String {
    if !(c.is_finite() && c > 0.0) {
        return "0".into();
    }
    let decimals = (2 - c.log10().floor() as i32).clamp(0, 9) as usize;
    format!("{c:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_runs_blue_to_red_and_formats_three_digits() {
        assert_eq!(compliance_rgb(0.0), [44, 123, 182]);
        assert_eq!(compliance_rgb(1.0), [215, 25, 28]);
        assert_eq!(compliance_rgb(7.0), [215, 25, 28]);
        assert_eq!(compliance_rgb(0.5), [255, 255, 191]);
        assert_eq!(compliance_rgb(0.125), [108, 170, 208]);
        assert_eq!(format_compliance(110.758), "111");
        assert_eq!(format_compliance(4.4798), "4.48");
        assert_eq!(format_compliance(0.019672), "0.0197");
        assert_eq!(format_compliance(0.0), "0");
    }
}
