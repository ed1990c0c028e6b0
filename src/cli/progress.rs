//! The progress bar the long stages show on stderr: only on a terminal, without
//! `--quiet`, and only once the work has taken more than a second. Part of the binary.

/// A progress bar on stderr that shows itself only on a terminal, without `--quiet`,
/// and only once the work has taken more than a second.
pub struct Progress {
    bar: indicatif::ProgressBar,
    start: std::time::Instant,
    enabled: bool,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    pub fn new(label: &'static str, quiet: bool) -> Progress {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::hidden();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} ({eta} left)")
                .expect("static template")
                .progress_chars("=> "),
        );
        bar.set_prefix(label);
        Progress { bar, start: std::time::Instant::now(), enabled: !quiet && std::io::stderr().is_terminal(), shown: false.into() }
    }
    pub fn update(&self, done: usize, total: usize) {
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
