//! The G-code text `simulate` replays, read strictly: lines to commands and words.
//! Knows no geometry and no plan; never panics. Words are separated by white space
//! (`G1 X1 Y2`, not `G1X1Y2`), numbers are plain decimals (no exponent, no `inf`/`nan`),
//! a comment runs from `;` to the end of the line.

use super::{SimError, SimErrorKind};

/// The largest magnitude a number may have (mm, degrees, mm/min, ms): beyond it the text
/// is not a print and the arithmetic would lose all precision.
const MAX_NUMBER: f64 = 1e9;

/// One command of the text.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Command {
    /// `G0`/`G1`: the words, each letter at most once, letters checked against the axes.
    Move(Vec<(char, f64)>),
    /// `G4 P<ms>` or `G4 S<s>`: a dwell, seconds.
    Dwell(f64),
    /// `G28`: homing; the letters given (none: every axis).
    Home(Vec<char>),
    /// `G92 E<e>`: sets the extruder position (absolute extrusion).
    SetExtruder(f64),
    /// `M83` (true) or `M82` (false).
    RelativeExtrusion(bool),
    /// `G90`, and every code accepted and ignored.
    Ignored,
}

/// A command with its 1-based line number.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Line {
    pub(crate) number: usize,
    pub(crate) command: Command,
}

/// The parsed text: every command in order, and the line of the `; wireplan` header.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Parsed {
    pub(crate) lines: Vec<Line>,
}

fn err(line: usize, kind: SimErrorKind, message: String) -> SimError {
    SimError { file: None, line: Some(line), kind, message }
}

/// A plain decimal number: `[+-]digits[.digits]` or `[+-].digits`, finite and within
/// [`MAX_NUMBER`].
fn number(s: &str) -> Option<f64> {
    let body = s.strip_prefix(['+', '-']).unwrap_or(s);
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if (int.is_empty() && frac.is_empty()) || !digits(int) || !digits(frac) {
        return None;
    }
    let v: f64 = s.parse().ok()?;
    (v.is_finite() && v.abs() <= MAX_NUMBER).then_some(v)
}

/// Parses `text`; `axes` are the letters a move may carry (X Y Z E F and the profile's
/// rotary axes). Refuses text without a `; wireplan` header line before its first move.
pub(crate) fn parse(text: &str, axes: &[char]) -> Result<Parsed, SimError> {
    let mut lines = Vec::new();
    let mut header = false;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let (code, comment) = match raw.split_once(';') {
            Some((c, m)) => (c, Some(m)),
            None => (raw, None),
        };
        if comment.is_some_and(|m| m.trim_start().starts_with("wireplan")) && code.trim().is_empty() {
            header = true;
        }
        let mut tokens = code.split_whitespace();
        let Some(first) = tokens.next() else { continue };
        let cmd = first.to_ascii_uppercase();
        let (letter, num) = cmd.split_at(cmd.chars().next().map_or(0, char::len_utf8));
        let code_ok = matches!(letter, "G" | "M" | "T") && !num.is_empty() && num.bytes().all(|b| b.is_ascii_digit() || b == b'.');
        if !code_ok {
            return Err(err(n, SimErrorKind::Syntax, format!("`{}` is not a G, M or T code (a line starts with one, words separated by spaces)", clip(first))));
        }
        let whole: Option<u32> = if num.contains('.') { None } else { num.parse().ok() };
        let words = || tokens.clone().map(|t| word(n, t)).collect::<Result<Vec<_>, _>>();
        let command = match (letter, whole) {
            ("G", Some(0 | 1)) => {
                if !header {
                    return Err(err(n, SimErrorKind::NotWireplan, "not wireplan's G-code: no `; wireplan` header line before the first move".into()));
                }
                let mut ws: Vec<(char, f64)> = Vec::new();
                for (l, v) in words()? {
                    let Some(v) = v else {
                        return Err(err(n, SimErrorKind::Syntax, format!("`{cmd}`: the word {l} has no number")));
                    };
                    if !axes.contains(&l) {
                        let known: String = axes.iter().map(|c| format!(" {c}")).collect();
                        return Err(err(n, SimErrorKind::Syntax, format!("`{cmd}`: the letter {l} is not an axis of the plan's profile (a move takes{known})")));
                    }
                    if ws.iter().any(|&(k, _)| k == l) {
                        return Err(err(n, SimErrorKind::Syntax, format!("`{cmd}`: the letter {l} is given twice")));
                    }
                    ws.push((l, v));
                }
                Command::Move(ws)
            }
            ("G", Some(2 | 3)) => return Err(err(n, SimErrorKind::Unsupported, format!("arcs ({cmd}) are not supported: wireplan writes straight moves only"))),
            ("G", Some(4)) => {
                let mut secs = 0.0;
                for (l, v) in words()? {
                    match (l, v) {
                        ('P', Some(ms)) if ms >= 0.0 => secs += ms / 1000.0,
                        ('S', Some(s)) if s >= 0.0 => secs += s,
                        _ => return Err(err(n, SimErrorKind::Syntax, "G4 takes P<milliseconds> or S<seconds>, zero or more".into())),
                    }
                }
                Command::Dwell(secs)
            }
            ("G", Some(20)) => return Err(err(n, SimErrorKind::Unsupported, "inches (G20) are not supported: wireplan's G-code is in millimetres".into())),
            ("G", Some(28)) => Command::Home(words()?.into_iter().map(|(l, _)| l).collect()),
            ("G", Some(91)) => return Err(err(n, SimErrorKind::Unsupported, "relative positioning (G91) is not supported: only absolute positions (G90) can be replayed".into())),
            ("G", Some(92)) => {
                let mut e = None;
                for (l, v) in words()? {
                    match (l, v) {
                        ('E', Some(x)) => e = Some(x),
                        _ => return Err(err(n, SimErrorKind::Unsupported, format!("G92 {l}: setting the position of an axis other than E is not supported"))),
                    }
                }
                Command::SetExtruder(e.unwrap_or(0.0))
            }
            ("M", Some(82)) => Command::RelativeExtrusion(false),
            ("M", Some(83)) => Command::RelativeExtrusion(true),
            _ => Command::Ignored,
        };
        lines.push(Line { number: n, command });
    }
    if !header {
        return Err(SimError { file: None, line: None, kind: SimErrorKind::NotWireplan, message: "not wireplan's G-code: no `; wireplan` header line".into() });
    }
    Ok(Parsed { lines })
}

/// One word: an ASCII letter (upper-cased) and an optional plain number.
fn word(n: usize, t: &str) -> Result<(char, Option<f64>), SimError> {
    let mut chars = t.chars();
    let l = chars.next().map(|c| c.to_ascii_uppercase());
    let rest = chars.as_str();
    match l {
        Some(l) if l.is_ascii_uppercase() => {
            if rest.is_empty() {
                return Ok((l, None));
            }
            match number(rest) {
                Some(v) => Ok((l, Some(v))),
                None => Err(err(n, SimErrorKind::Syntax, format!("the word `{}` does not parse (a letter and a plain decimal number)", clip(t)))),
            }
        }
        _ => Err(err(n, SimErrorKind::Syntax, format!("the word `{}` does not start with a letter", clip(t)))),
    }
}

/// At most 40 characters of a token, for messages.
fn clip(t: &str) -> String {
    let s: String = t.chars().take(40).collect();
    if s.len() < t.len() {
        format!("{s}…")
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AXES: [char; 7] = ['X', 'Y', 'Z', 'E', 'F', 'B', 'C'];

    #[test]
    fn numbers_are_plain_decimals() {
        for (s, v) in [("1", 1.0), ("-2.5", -2.5), ("+.5", 0.5), ("3.", 3.0), ("0.000", 0.0)] {
            assert_eq!(number(s), Some(v), "{s}");
        }
        for s in ["", "-", ".", "1e5", "inf", "NaN", "1.2.3", "--1", "0x10", "1e999", "2000000000"] {
            assert_eq!(number(s), None, "{s}");
        }
    }

    #[test]
    fn commands_words_and_comments() {
        let text = "; wireplan test\nG21 ; mm\n\nG90\nM83\nG28\nG0 B10.000 C-5 F3000 ; turn\ng1 x1 y2 z3 e0.5 f300\nG4 P500\nG4 S1.5\nG92 E0\nM104 S0 whatever text\n";
        let p = parse(text, &AXES).unwrap();
        let cmds: Vec<_> = p.lines.iter().map(|l| (l.number, l.command.clone())).collect();
        assert_eq!(
            cmds,
            vec![
                (2, Command::Ignored),
                (4, Command::Ignored),
                (5, Command::RelativeExtrusion(true)),
                (6, Command::Home(vec![])),
                (7, Command::Move(vec![('B', 10.0), ('C', -5.0), ('F', 3000.0)])),
                (8, Command::Move(vec![('X', 1.0), ('Y', 2.0), ('Z', 3.0), ('E', 0.5), ('F', 300.0)])),
                (9, Command::Dwell(0.5)),
                (10, Command::Dwell(1.5)),
                (11, Command::SetExtruder(0.0)),
                (12, Command::Ignored),
            ]
        );
    }

    #[test]
    fn refusals_name_the_line() {
        let cases = [
            ("G0 X1\n", "no `; wireplan` header line before the first move", Some(1)),
            ("; other\n", "no `; wireplan` header", None),
            ("; wireplan\nG0 X1 Q2\n", "the letter Q is not an axis", Some(2)),
            ("; wireplan\nG0 X1 X2\n", "given twice", Some(2)),
            ("; wireplan\nG0 X1e3\n", "`X1e3` does not parse", Some(2)),
            ("; wireplan\nG0 Xnan\n", "does not parse", Some(2)),
            ("; wireplan\nG0 X\n", "has no number", Some(2)),
            ("; wireplan\nG1X1Y2\n", "not a G, M or T code", Some(2)),
            ("; wireplan\n\nG91\n", "relative positioning (G91)", Some(3)),
            ("; wireplan\nG2 X1 Y1 I1 J0\n", "arcs", Some(2)),
            ("; wireplan\nG20\n", "inches", Some(2)),
            ("; wireplan\nG92 X0\n", "other than E", Some(2)),
            ("; wireplan\nG4 P-1\n", "G4 takes", Some(2)),
            ("; wireplan\nhello world\n", "not a G, M or T code", Some(2)),
            ("; wireplan\nX10 Y10\n", "not a G, M or T code", Some(2)),
            ("; wireplan\nG0 \u{00e9}1\n", "does not start with a letter", Some(2)),
        ];
        for (text, want, line) in cases {
            let e = parse(text, &AXES).unwrap_err();
            assert!(e.message.contains(want), "{text:?}: {e}");
            assert_eq!(e.line, line, "{text:?}: {e}");
        }
    }

    #[test]
    fn garbage_never_panics() {
        let mut seed = 0x2545_f491_u64;
        let alphabet: Vec<char> = "GMTXYZBCEFPS0123456789.-+ ;\n\té€\u{0}wireplan".chars().collect();
        for _ in 0..3000 {
            let len = (seed % 120) as usize;
            let mut s = String::from("; wireplan\n");
            for _ in 0..len {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                s.push(alphabet[(seed % alphabet.len() as u64) as usize]);
            }
            let _ = parse(&s, &AXES);
        }
    }
}
