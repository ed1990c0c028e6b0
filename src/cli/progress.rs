//! The progress the long stages report on stderr: a bar (only on a terminal, without
//! `--quiet`, and only once the work has taken more than a second), or with
//! `--progress json` one JSON line per update for programs that run wireplan (the Blender
//! add-on). Part of the binary; measures nothing itself.

use std::io::Write;

/// How progress is reported (`--progress`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressMode {
    /// A progress bar on a terminal (none with `--quiet` or when stderr is not a terminal).
    Bar,
    /// One line per update on stderr, `{"stage":"collision graph","done":D,"total":T}`,
    /// whether or not stderr is a terminal and even with `--quiet`; `done` only grows
    /// while `total` stays the same.
    Json,
}

/// A stage's progress on stderr, as `ProgressMode` says.
pub struct Progress {
    bar: indicatif::ProgressBar,
    label: &'static str,
    start: std::time::Instant,
    enabled: bool,
    json: bool,
    shown: std::sync::atomic::AtomicBool,
    /// The last (done, total) written as JSON: repeats, and updates that arrive after a
    /// larger one from another thread, are not written.
    last: std::sync::Mutex<Option<(usize, usize)>>,
}

impl Progress {
    pub fn new(label: &'static str, quiet: bool, mode: ProgressMode) -> Progress {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::hidden();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} ({eta} left)")
                .expect("static template")
                .progress_chars("=> "),
        );
        bar.set_prefix(label);
        let json = mode == ProgressMode::Json;
        Progress {
            bar,
            label,
            start: std::time::Instant::now(),
            enabled: !json && !quiet && std::io::stderr().is_terminal(),
            json,
            shown: false.into(),
            last: None.into(),
        }
    }
    pub fn update(&self, done: usize, total: usize) {
        if self.json {
            // Updates come from several threads: the lock keeps lines whole and in order.
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            if last.is_none_or(|(d, t)| t != total || done > d) {
                *last = Some((done, total));
                let line = serde_json::json!({ "stage": self.label, "done": done, "total": total });
                // Best effort: a closed stderr must not stop the planning.
                let _ = writeln!(std::io::stderr().lock(), "{line}");
            }
            return;
        }
        if !self.enabled {
            return;
        }
        if !self.shown.load(std::sync::atomic::Ordering::Relaxed) && self.start.elapsed().as_secs_f64() > 1.0 {
            self.shown.store(true, std::sync::atomic::Ordering::Relaxed);
            self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
    }
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
