//! Reads FDM G-code text, such as CuraEngine's WirePrint output, into wire segments:
//! every G0/G1 move that changes the position while the extruder advances is one strand.
//! Tracks G90/G91, M82/M83, G92, G28, feeds and G4 dwells to report the filament fed,
//! the wire length and an estimated time. Takes text, not files; writes no G-code and does
//! not judge the strands (no collision model for a 3-axis head).

use glam::DVec3;
use serde::Serialize;

/// What a G-code program extrudes, in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GcodeWires {
    /// Extruding moves as (start, end), machine coordinates, mm.
    #[serde(skip)]
    pub segments: Vec<[DVec3; 2]>,
    /// Extruding moves before the first `;LAYER:` comment (CuraEngine's WirePrint skirt,
    /// drawn 5 mm around the footprint, and any prime line): `segments[..preamble]`. Zero
    /// when the text has no `;LAYER:` comment.
    pub preamble: usize,
    /// Maximal runs of extruding moves, each starting where the previous one ended.
    pub runs: usize,
    /// Filament fed by the extruding moves (sum of their E increases), mm.
    pub filament_mm: f64,
    /// Total length of the extruding moves, mm.
    pub wire_length_mm: f64,
    /// Every move at its feed plus every dwell, seconds (no acceleration model).
    pub time_s: f64,
    /// The `;TIME:` header CuraEngine writes, seconds, when present.
    pub declared_time_s: Option<f64>,
    /// Lines read.
    pub lines: usize,
    /// G0/G1 moves read.
    pub moves: usize,
}

/// Why a G-code text was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GcodeError {
    /// A word that is not a letter and a finite number, or a command this reader does not
    /// interpret where geometry depends on it.
    #[error("line {line}: {message}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// More extruding moves than the limit.
    #[error("more than {limit} extruding moves")]
    TooLarge {
        /// The limit.
        limit: usize,
    },
}

/// Parses `text` (module docs); refuses more than `max_segments` extruding moves.
///
/// ```
/// let g = "G21\nG90\nM82\nG92 E0\nG0 X0 Y0 Z0.3 F6000\nG1 X10 E0.5 F1200\nG1 Y10 E1.0\nG4 P500\n";
/// let w = wireplan::io::gcode_read::read_gcode(g, 1000).unwrap();
/// assert_eq!(w.segments.len(), 2);
/// assert_eq!(w.runs, 1);
/// assert!((w.wire_length_mm - 20.0).abs() < 1e-12);
/// assert!((w.filament_mm - 1.0).abs() < 1e-12);
/// ```
///
/// # Errors
/// Malformed numbers, arc moves (G2/G3), and too many extruding moves.
pub fn read_gcode(text: &str, max_segments: usize) -> Result<GcodeWires, GcodeError> {
    let mut pos = DVec3::ZERO;
    let mut e = 0.0f64;
    let mut feed = 1500.0f64; // mm/min until the first F
    let mut relative = false;
    let mut relative_e = false;
    let mut out = GcodeWires { segments: Vec::new(), preamble: 0, runs: 0, filament_mm: 0.0, wire_length_mm: 0.0, time_s: 0.0, declared_time_s: None, lines: 0, moves: 0 };
    let mut last_end: Option<DVec3> = None;
    let mut first_layer: Option<usize> = None;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        out.lines = line_no;
        if first_layer.is_none() && raw.trim_start().starts_with(";LAYER:") {
            first_layer = Some(out.segments.len());
        }
        if out.declared_time_s.is_none() {
            if let Some(t) = raw.trim().strip_prefix(";TIME:") {
                out.declared_time_s = t.trim().parse::<f64>().ok().filter(|x| x.is_finite());
            }
        }
        let words = match words(raw) {
            Ok(w) => w,
            // Only G commands carry geometry; other lines (M117 messages, T, firmware
            // extras) are not read further.
            Err(_) if !starts_with_g(raw) => continue,
            Err(message) => return Err(GcodeError::Syntax { line: line_no, message }),
        };
        let Some(&(letter, code)) = words.first() else { continue };
        // Whole command numbers only (G1, M83); sub-codes such as G29.1 are not read.
        let code = (code.fract() == 0.0 && (0.0..1e6).contains(&code)).then_some(code as u32);
        let get = |c: char| words.iter().skip(1).find(|(l, _)| *l == c).map(|(_, v)| *v);
        let syntax = |message: String| GcodeError::Syntax { line: line_no, message };
        match (letter, code) {
            ('G', Some(0 | 1)) => {
                out.moves += 1;
                if let Some(f) = get('F') {
                    if f > 0.0 {
                        feed = f;
                    }
                }
                let mut next = pos;
                for (k, c) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                    if let Some(v) = get(c) {
                        next[k] = if relative { pos[k] + v } else { v };
                    }
                }
                let next_e = match get('E') {
                    Some(v) if relative_e => e + v,
                    Some(v) => v,
                    None => e,
                };
                let de = next_e - e;
                let len = pos.distance(next);
                out.time_s += if len > 0.0 { len } else { de.abs() } / feed * 60.0;
                if len > 1e-9 && de > 0.0 {
                    if out.segments.len() >= max_segments {
                        return Err(GcodeError::TooLarge { limit: max_segments });
                    }
                    if last_end != Some(pos) {
                        out.runs += 1;
                    }
                    out.segments.push([pos, next]);
                    out.filament_mm += de;
                    out.wire_length_mm += len;
                    last_end = Some(next);
                } else if len > 1e-9 {
                    last_end = None;
                }
                pos = next;
                e = next_e;
            }
            ('G', Some(c @ (2 | 3))) => return Err(syntax(format!("arc move G{c} is not read (only straight G0/G1 moves)"))),
            ('G', Some(4)) => {
                let ms = get('P').unwrap_or(0.0) + get('S').unwrap_or(0.0) * 1000.0;
                out.time_s += ms.max(0.0) / 1000.0;
            }
            ('G', Some(90)) => {
                relative = false;
                relative_e = false;
            }
            ('G', Some(91)) => {
                relative = true;
                relative_e = true;
            }
            ('M', Some(82)) => relative_e = false,
            ('M', Some(83)) => relative_e = true,
            ('G', Some(92)) => {
                let any = ['X', 'Y', 'Z', 'E'].iter().any(|&c| get(c).is_some());
                for (k, c) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                    if let Some(v) = get(c) {
                        pos[k] = v;
                    } else if !any {
                        pos[k] = 0.0;
                    }
                }
                e = get('E').unwrap_or(if any { e } else { 0.0 });
                last_end = None;
            }
            ('G', Some(28)) => {
                let any = ['X', 'Y', 'Z'].iter().any(|&c| words.iter().skip(1).any(|(l, _)| *l == c));
                for (k, c) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                    if !any || words.iter().skip(1).any(|(l, _)| *l == c) {
                        pos[k] = 0.0;
                    }
                }
                last_end = None;
            }
            _ => {}
        }
    }
    out.preamble = first_layer.unwrap_or(0);
    Ok(out)
}

impl GcodeWires {
    /// The extruding moves after the preamble: the model's strands.
    pub fn model_segments(&self) -> &[[DVec3; 2]] {
        &self.segments[self.preamble.min(self.segments.len())..]
    }
}

fn starts_with_g(raw: &str) -> bool {
    let t = raw.trim_start();
    let t = t.strip_prefix(['N', 'n']).map(|r| r.trim_start_matches(|c: char| c.is_ascii_digit() || c.is_whitespace())).unwrap_or(t);
    t.starts_with(['G', 'g'])
}

/// The words of one line (comments and the checksum removed), each a letter and a number.
/// A letter with no number (as in `G28 X`) reads as 0.
fn words(raw: &str) -> Result<Vec<(char, f64)>, String> {
    let mut s = String::with_capacity(raw.len());
    let mut depth = 0usize;
    for ch in raw.chars() {
        match ch {
            ';' if depth == 0 => break,
            '*' if depth == 0 => break,
            '(' => depth += 1,
            ')' if depth > 0 => depth -= 1,
            _ if depth == 0 => s.push(ch),
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut chars = s.trim().chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_whitespace() {
            continue;
        }
        if !c.is_ascii_alphabetic() {
            return Err(format!("unexpected character {c:?}"));
        }
        let letter = c.to_ascii_uppercase();
        let mut num = String::new();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() || d == '.' || d == '-' || d == '+' {
                num.push(d);
                chars.next();
            } else if d.is_whitespace() && num.is_empty() {
                chars.next();
            } else {
                break;
            }
        }
        if letter == 'N' {
            continue; // line number
        }
        let v = if num.is_empty() {
            0.0
        } else {
            match num.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => return Err(format!("bad number {num:?} after {letter}")),
            }
        };
        out.push((letter, v));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_retractions_and_runs() {
        let g = "\
;FLAVOR:Marlin
;TIME:123
G28 ;Home
G92 E0
G1 F200 E3 ; prime, no motion: not a strand
G92 E0
G0 F6000 X0 Y0 Z1
G1 F600 X10 Y0 Z1 E1
G1 X10 Y10 E2
G1 F1500 E-4 ; retract
;LAYER:0
G0 X20 Y20
G1 F1500 E2 ; unretract
G1 F600 X20 Y20 Z6 E2.5
G4 P250
M83
G1 X25 E0.5 ; relative E
G91
G1 X5 E0.5 ; relative XYZ too
G90
G1 X40 Y20 Z6 ; no extrusion: travel
(a comment) G1 X50 E9
";
        let w = read_gcode(g, 100).unwrap();
        assert_eq!(w.declared_time_s, Some(123.0));
        assert_eq!(w.segments.len(), 6);
        assert_eq!(w.segments[3], [DVec3::new(20.0, 20.0, 6.0), DVec3::new(25.0, 20.0, 6.0)]);
        assert_eq!(w.segments[4], [DVec3::new(25.0, 20.0, 6.0), DVec3::new(30.0, 20.0, 6.0)]);
        assert_eq!(w.segments[5], [DVec3::new(40.0, 20.0, 6.0), DVec3::new(50.0, 20.0, 6.0)]);
        // Runs: (0,0,1)→(10,10,1); after the travel, (20,20,1) up and along to (30,20,6);
        // after the travel to X40, the last one (absolute E again after G90: 3.5 → 9).
        assert_eq!(w.runs, 3);
        assert_eq!(w.preamble, 2);
        assert_eq!(w.model_segments().len(), 4);
        assert!((w.filament_mm - (1.0 + 1.0 + 0.5 + 0.5 + 0.5 + 5.5)).abs() < 1e-12, "{}", w.filament_mm);
        assert!((w.wire_length_mm - (10.0 + 10.0 + 5.0 + 5.0 + 5.0 + 10.0)).abs() < 1e-12);
        assert!(w.time_s > 0.25);
    }

    #[test]
    fn refusals_name_the_line_and_nothing_panics() {
        assert_eq!(read_gcode("G1 X1\nG1 X1.2.3 E1\n", 10).unwrap_err(), GcodeError::Syntax { line: 2, message: "bad number \"1.2.3\" after X".into() });
        assert!(matches!(read_gcode("G2 X1 Y1 I1 J0 E1\n", 10), Err(GcodeError::Syntax { line: 1, .. })));
        assert!(matches!(read_gcode("G1 X1 E1\nG1 X2 E2\n", 1), Err(GcodeError::TooLarge { limit: 1 })));
        assert!(matches!(read_gcode("G1 X--1 E1\n", 10), Err(GcodeError::Syntax { .. })));
        assert!(matches!(read_gcode("G1 X1 #\n", 10), Err(GcodeError::Syntax { .. })));
        // Messages on M lines are not geometry.
        assert_eq!(read_gcode("M117 Printing: 10%!\nG1 X1 E1\n", 10).unwrap().segments.len(), 1);
        for junk in ["", "\n\n", "%", "G1 X", "G1 X- E", "((((", "G1 *12 X3", "é", "G92", "G28 X", "M83\nG1 X1 E-1"] {
            let _ = read_gcode(junk, 10);
        }
    }
}
