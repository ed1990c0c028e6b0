//! A self-contained HTML preview of a schedule: the schedule JSON embedded in the page, a
//! small 2D-canvas renderer in inline JavaScript (`preview.js`) with orbit (drag) and
//! zoom (wheel), a slider and a play button stepping through the print order, and the
//! nozzle cone drawn along the current step's orientation, and the moves that led to the
//! current step (lift, platform turn, travel, approach: `crate::motion`, in the printing
//! frame) as a dashed path. No network, no libraries.
//!
//! For tests and scripts the page reads `?step=N` (and `azimuth`, `elevation`, and `play`
//! to start playing), exposes
//! `window.wireplan = { step, setStep(n), printedCount() }`, and keeps its state as JSON
//! in `<pre id="state">`.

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
<div id="bar"><button id="play" type="button">Play</button><input id="step" type="range" min="0" max="0" value="0" aria-label="printed steps"><span id="label"></span></div>
<pre id="state"></pre>
<script id="schedule" type="application/json">@SCHEDULE@</script>
<script id="moves" type="application/json">@MOVES@</script>
<script>
@SCRIPT@
</script>
</body>
</html>
"#;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The preview page of a schedule, byte-stable.
///
/// # Errors
/// An invalid schedule; the JSON serialiser failing.
pub fn render_html(s: &Schedule) -> Result<String, RenderError> {
    s.validate()?;
    let json = serde_json::to_string(s).map_err(|e| RenderError::Encode(e.to_string()))?;
    // Inside <script> nothing may read as markup: escape the three characters that could.
    let json = json.replace('<', "\\u003c").replace('>', "\\u003e").replace('&', "\\u0026");
    // The moves before each step, rounded to 0.01 mm; none where no safe motion exists
    // (the page says so).
    let paths: Option<Vec<Vec<[f64; 3]>>> = crate::motion::plan_motion(s).ok().map(|m| {
        crate::motion::model_paths(s, &m).into_iter().map(|p| p.into_iter().map(|v| v.map(|x| (x * 100.0).round() / 100.0 + 0.0)).collect()).collect()
    });
    let moves = serde_json::to_string(&paths).map_err(|e| RenderError::Encode(e.to_string()))?;
    let name = s.source.as_deref().unwrap_or("schedule");
    let title = format!("wireplan preview: {name} ({}, {} steps)", s.status, s.steps.len());
    // Script first (it holds no placeholder), then the data, then the title, whose
    // placeholder comes first in the page: text inside the data is never replaced.
    Ok(PAGE.replacen("@SCRIPT@", SCRIPT, 1).replacen("@MOVES@", &moves, 1).replacen("@SCHEDULE@", &json, 1).replacen("@TITLE@", &esc(&title), 1))
}
