//! A self-contained HTML preview of a schedule: the schedule JSON embedded in the page, a
//! small 2D-canvas renderer in inline JavaScript (`preview.js`) with orbit (drag) and
//! zoom (wheel), a slider and a play button stepping through the print order, and the
//! nozzle cone drawn along the current step's orientation, and the moves that led to the
//! current step (lift, platform turn, travel, approach: `crate::motion`, in the printing
//! frame) as a dashed path. No network, no libraries. When the schedule carries
//! `stiffness`, a checkbox colours the nodes by touch compliance (the nodes touched by the
//! steps printed so far, each its largest start/end compliance so far, on the pictures'
//! ramp and scale: `super::compliance`), and the label names the current step's start and
//! end compliance; without it the page has neither the checkbox nor the ramp's data.
//!
//! For tests and scripts the page reads `?step=N` (and `azimuth`, `elevation`, `play`
//! to start playing, `compliance` to start with the nodes coloured), exposes
//! `window.wireplan = { step, setStep(n), printedCount(), setCompliance(on) }`, and keeps
//! its state as JSON in `<pre id="state">`.

use super::compliance::{node_compliance, COMPLIANCE_RAMP};
use super::RenderError;
use crate::schedule::Schedule;

const SCRIPT: &str = include_str!("preview.js");

const PAGE: &str = r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>@TITLE@</title>
<style>
html, body { margin: 0; height: 100%; background: #ffffff; font: 13px system-ui, sans-serif; color: #222; overflow: hidden; }
#view { display: block; width: 100vw; height: calc(100vh - 44px); cursor: grab; touch-action: none; }
#bar { display: flex; align-items: center; gap: 10px; height: 44px; padding: 0 12px; box-sizing: border-box; border-top: 1px solid #ddd; background: #f7f7f7; }
#step { flex: 1; }
#play { width: 64px; }
#label { min-width: 260px; font-variant-numeric: tabular-nums; }
#state { display: none; }
</style>
</head>
<body>
<canvas id="view"></canvas>
<div id="bar"><button id="play" type="button">Play</button><input id="step" type="range" min="0" max="0" value="0" aria-label="printed steps">@TOGGLE@<span id="label"></span></div>
<pre id="state"></pre>
<script id="schedule" type="application/json">@SCHEDULE@</script>
<script id="moves" type="application/json">@MOVES@</script>
@COMPLIANCE@<script>
@SCRIPT@
</script>
</body>
</html>
"#;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// JSON that may stand inside `<script>`: nothing in it reads as markup (the three
/// characters that could are escaped as JSON's `\uXXXX`).
fn script_safe(json: &str) -> String {
    json.replace('<', "\\u003c").replace('>', "\\u003e").replace('&', "\\u0026")
}

/// The preview page of a schedule, byte-stable.
///
/// # Errors
/// An invalid schedule; the JSON serialiser failing.
pub fn render_html(s: &Schedule) -> Result<String, RenderError> {
    s.validate()?;
    let json = serde_json::to_string(s).map_err(|e| RenderError::Encode(e.to_string()))?;
    let json = script_safe(&json);
    // The moves before each step, rounded to 0.01 mm; none where no safe motion exists
    // (the page says so).
    let paths: Option<Vec<Vec<[f64; 3]>>> = crate::motion::plan_motion(s).ok().map(|m| {
        crate::motion::model_paths(s, &m).into_iter().map(|p| p.into_iter().map(|v| v.map(|x| (x * 100.0).round() / 100.0 + 0.0)).collect()).collect()
    });
    let moves = serde_json::to_string(&paths).map_err(|e| RenderError::Encode(e.to_string()))?;
    // The compliance ramp and its scale, only for a schedule with stiffness figures.
    let (toggle, compliance) = match &s.stiffness {
        None => (String::new(), String::new()),
        Some(_) => {
            let nc = node_compliance(s)?;
            let data = serde_json::json!({ "ramp": COMPLIANCE_RAMP, "clamp_mm_per_n": nc.clamp_mm_per_n, "clamp_is_p95": nc.clamp_is_p95, "top_label": nc.top_label() });
            let data = script_safe(&serde_json::to_string(&data).map_err(|e| RenderError::Encode(e.to_string()))?);
            (
                r#"<label id="colour-by"><input id="compliance" type="checkbox"> nodes by compliance</label>"#.to_string(),
                format!("<script id=\"compliance-data\" type=\"application/json\">{data}</script>\n"),
            )
        }
    };
    let name = s.source.as_deref().unwrap_or("schedule");
    let title = format!("wireplan preview: {name} ({}, {} steps)", s.status, s.steps.len());
    // Script first (it holds no placeholder), then the data, then the title, whose
    // placeholder comes first in the page: text inside the data is never replaced. The
    // toggle's and the compliance data's placeholders come before the schedule's.
    Ok(PAGE.replacen("@SCRIPT@", SCRIPT, 1)
        .replacen("@COMPLIANCE@", &compliance, 1)
        .replacen("@MOVES@", &moves, 1)
        .replacen("@TOGGLE@", &toggle, 1)
        .replacen("@SCHEDULE@", &json, 1)
        .replacen("@TITLE@", &esc(&title), 1))
}
