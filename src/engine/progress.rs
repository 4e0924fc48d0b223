//! Progress: a bar on a terminal; plain lines where standard error is not
//! one (a Slurm job's log, a Kubernetes pod's, a pipe), a line at most
//! every [`LINE_SECONDS`] seconds (or what `AFFCORE_PROGRESS_SECONDS`
//! sets; 0 prints every update) with the rate and the time left; nothing
//! unless asked. A library that shows progress its own way (Python's
//! `affcore.run(progress=True)`) installs a [`Sink`] with [`set_sink`]
//! instead, which every display then calls.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Seconds between two progress lines by default.
pub const LINE_SECONDS: f64 = 10.0;

/// A progress display (see the module's documentation); shared across
/// threads.
pub struct Progress {
    inner: Inner,
}

enum Inner {
    Bar(ProgressBar),
    Lines(Mutex<Lines>),
    Sink(Mutex<SinkState>),
    Hidden,
}

/// One update of a display, as a [`Sink`] gets it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Update<'a> {
    /// What is counted (`sessions`, `samples`, `episodes`, ...).
    pub unit: &'a str,
    /// The count so far.
    pub position: u64,
    /// The count the work ends at (0 while unknown).
    pub length: u64,
    /// Whether the work is done (the display is cleared).
    pub finished: bool,
}

/// Where a library's progress goes instead of the terminal: called from
/// the run's threads, at most every [`SINK_INTERVAL`] per display (and at
/// every display's end).
pub type Sink = Arc<dyn Fn(Update<'_>) + Send + Sync>;

/// The shortest time between two calls of a [`Sink`] for one display.
pub const SINK_INTERVAL: Duration = Duration::from_millis(100);

static SINK: Mutex<Option<Sink>> = Mutex::new(None);

/// Makes every display shown from now on call `sink` (None: the terminal
/// again); returns the one it replaces.
pub fn set_sink(sink: Option<Sink>) -> Option<Sink> {
    match SINK.lock() {
        Ok(mut current) => std::mem::replace(&mut *current, sink),
        Err(poisoned) => std::mem::replace(&mut *poisoned.into_inner(), sink),
    }
}

struct SinkState {
    sink: Sink,
    unit: String,
    length: u64,
    position: u64,
    called: Option<Instant>,
}

impl SinkState {
    fn call(&mut self, finished: bool) {
        self.called = Some(Instant::now());
        (self.sink)(Update {
            unit: &self.unit,
            position: self.position,
            length: self.length,
            finished,
        });
    }
}

struct Lines {
    unit: String,
    length: u64,
    position: u64,
    started: Instant,
    printed: Option<Instant>,
    every: Duration,
}

/// The interval between plain lines: `setting` (`AFFCORE_PROGRESS_SECONDS`)
/// when it is a number of seconds, else [`LINE_SECONDS`], with a warning
/// (once a process) naming the value, so that a typo is not passed over.
fn line_interval(setting: Option<&str>) -> Duration {
    let default = Duration::from_secs_f64(LINE_SECONDS);
    let Some(text) = setting else {
        return default;
    };
    let parsed = text
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|s| *s >= 0.0)
        .and_then(|s| Duration::try_from_secs_f64(s).ok());
    parsed.unwrap_or_else(|| {
        static WARNED: std::sync::Once = std::sync::Once::new();
        WARNED.call_once(|| {
            eprintln!(
                "warning: AFFCORE_PROGRESS_SECONDS = {text:?}: not a number of seconds (0 or \
                 more); progress lines every {LINE_SECONDS} s"
            );
        });
        default
    })
}

/// A progress display counting `unit`: nothing unless `show`; a bar when
/// standard error is a terminal, else plain lines.
pub fn bar(show: bool, unit: &str) -> Progress {
    if !show {
        return Progress {
            inner: Inner::Hidden,
        };
    }
    let sink = SINK.lock().ok().and_then(|sink| sink.clone());
    if let Some(sink) = sink {
        return Progress {
            inner: Inner::Sink(Mutex::new(SinkState {
                sink,
                unit: unit.to_owned(),
                length: 0,
                position: 0,
                called: None,
            })),
        };
    }
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let every = line_interval(std::env::var("AFFCORE_PROGRESS_SECONDS").ok().as_deref());
        return Progress {
            inner: Inner::Lines(Mutex::new(Lines {
                unit: unit.to_owned(),
                length: 0,
                position: 0,
                started: Instant::now(),
                printed: None,
                every,
            })),
        };
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    let template = format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    Progress {
        inner: Inner::Bar(bar),
    }
}

impl Progress {
    /// The count the work ends at.
    pub fn set_length(&self, length: u64) {
        match &self.inner {
            Inner::Bar(bar) => bar.set_length(length),
            Inner::Lines(lines) => {
                if let Ok(mut lines) = lines.lock() {
                    lines.length = length;
                }
            }
            Inner::Sink(state) => {
                if let Ok(mut state) = state.lock() {
                    state.length = length;
                }
            }
            Inner::Hidden => {}
        }
    }

    /// The count so far.
    pub fn set_position(&self, position: u64) {
        self.update(|p| *p = position, |bar| bar.set_position(position));
    }

    /// Adds `delta` to the count.
    pub fn inc(&self, delta: u64) {
        self.update(|p| *p += delta, |bar| bar.inc(delta));
    }

    /// A line of its own (above the bar on a terminal).
    pub fn println(&self, line: impl AsRef<str>) {
        match &self.inner {
            Inner::Bar(bar) => bar.println(line),
            Inner::Lines(_) | Inner::Sink(_) => eprintln!("{}", line.as_ref()),
            Inner::Hidden => {}
        }
    }

    /// Removes the bar (lines stay as printed).
    pub fn finish_and_clear(&self) {
        match &self.inner {
            Inner::Bar(bar) => bar.finish_and_clear(),
            Inner::Sink(state) => {
                if let Ok(mut state) = state.lock() {
                    state.call(true);
                }
            }
            Inner::Lines(_) | Inner::Hidden => {}
        }
    }

    fn update(&self, lines: impl FnOnce(&mut u64), bar: impl FnOnce(&ProgressBar)) {
        match &self.inner {
            Inner::Bar(b) => bar(b),
            Inner::Lines(state) => {
                let Ok(mut state) = state.lock() else {
                    return;
                };
                lines(&mut state.position);
                let now = Instant::now();
                let due = state
                    .printed
                    .is_none_or(|at| now.duration_since(at) >= state.every);
                if due {
                    state.printed = Some(now);
                    eprintln!("{}", state.line(now));
                }
            }
            Inner::Sink(state) => {
                let Ok(mut state) = state.lock() else {
                    return;
                };
                lines(&mut state.position);
                let due = state.called.is_none_or(|at| at.elapsed() >= SINK_INTERVAL)
                    || (state.length > 0 && state.position >= state.length);
                if due {
                    state.call(false);
                }
            }
            Inner::Hidden => {}
        }
    }
}

impl Lines {
    /// `progress: 1200/5000 sessions, 24%, 310 sessions/s, about 12 s left`.
    fn line(&self, now: Instant) -> String {
        let seconds = now.duration_since(self.started).as_secs_f64();
        let rate = self.position as f64 / seconds.max(1e-9);
        let mut line = format!(
            "progress: {}/{} {} at {seconds:.0} s",
            self.position, self.length, self.unit
        );
        if self.length > 0 {
            let share = 100.0 * self.position as f64 / self.length as f64;
            line.push_str(&format!(", {share:.0}%"));
        }
        if self.position > 0 && seconds > 0.0 {
            line.push_str(&format!(", {} {}/s", rate_text(rate), self.unit));
            if self.length > self.position {
                let left = (self.length - self.position) as f64 / rate;
                line.push_str(&format!(", about {left:.0} s left"));
            }
        }
        line
    }
}

/// A rate with three significant figures at most.
fn rate_text(rate: f64) -> String {
    if rate >= 100.0 {
        format!("{rate:.0}")
    } else if rate >= 10.0 {
        format!("{rate:.1}")
    } else {
        format!("{rate:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_says_the_count_the_share_the_rate_and_the_time_left() {
        let started = Instant::now();
        let lines = Lines {
            unit: "sessions".to_owned(),
            length: 5000,
            position: 1200,
            started,
            printed: None,
            every: Duration::ZERO,
        };
        let line = lines.line(started + Duration::from_secs(4));
        assert_eq!(
            line,
            "progress: 1200/5000 sessions at 4 s, 24%, 300 sessions/s, about 13 s left"
        );
        let unknown = Lines {
            length: 0,
            position: 0,
            ..lines
        };
        assert_eq!(
            unknown.line(started + Duration::from_secs(1)),
            "progress: 0/0 sessions at 1 s"
        );
    }

    #[test]
    fn a_sink_gets_the_updates_of_displays_shown_after_it_is_set() {
        type Seen = Vec<(String, u64, u64, bool)>;
        let got: Arc<Mutex<Seen>> = Arc::default();
        let into = got.clone();
        let sink: Sink = Arc::new(move |u: Update<'_>| {
            if let Ok(mut got) = into.lock() {
                got.push((u.unit.to_owned(), u.position, u.length, u.finished));
            }
        });
        let before = set_sink(Some(sink));
        let hidden = bar(false, "episodes");
        let shown = bar(true, "sink-test units");
        set_sink(before);
        hidden.inc(5);
        shown.set_length(3);
        shown.inc(1); // the first update is due
        shown.inc(1); // within the interval: not called
        shown.inc(1); // the end: called
        shown.finish_and_clear();
        // Only this display's: a test beside it may show one meanwhile.
        let got: Vec<_> = got
            .lock()
            .map(|g| g.clone())
            .unwrap_or_default()
            .into_iter()
            .filter(|u| u.0 == "sink-test units")
            .collect();
        let s = |p, f| ("sink-test units".to_owned(), p, 3, f);
        assert_eq!(got, vec![s(1, false), s(3, false), s(3, true)]);
    }

    #[test]
    fn the_line_interval_is_the_settings_or_the_default_for_what_is_not_seconds() {
        assert_eq!(line_interval(None), Duration::from_secs(10));
        assert_eq!(line_interval(Some(" 2.5 ")), Duration::from_millis(2500));
        assert_eq!(line_interval(Some("0")), Duration::ZERO);
        // Not seconds, negative, NaN, or past what a Duration holds (1e30
        // made `from_secs_f64` panic): the default.
        for bad in ["abc", "-1", "NaN", "inf", "1e30", ""] {
            assert_eq!(line_interval(Some(bad)), Duration::from_secs(10), "{bad}");
        }
    }
}
