//! Progress bars and Ctrl-C handling for long runs (renders, RTL runs, lockstep campaigns).
//!
//! Bars draw on stderr only when stderr is a terminal, so logs, pipes and CI output stay
//! clean. Ctrl-C sets a flag that run loops poll ([`interrupted`]) so they can stop at a
//! cycle boundary and close their VCDs; a second Ctrl-C exits at once (status 130).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;
use std::time::Duration;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Installs the Ctrl-C handler (idempotent). The first Ctrl-C asks loops to stop; the
/// second one exits the process with status 130.
pub fn install_interrupt_handler() {
    INSTALL.call_once(|| {
        // If a handler is already installed (embedding program), keep theirs.
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: stopping at the next cycle boundary (Ctrl-C again to abort)");
        });
    });
}

/// True once Ctrl-C was pressed (after [`install_interrupt_handler`]).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// Sets the interrupt flag as Ctrl-C would (tests, and loops that stop their peers).
pub fn request_interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// A progress bar that is a no-op unless stderr is a terminal.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar counting to `total` `unit`s (for example "cycles"), labelled `what`.
    pub fn new(total: u64, unit: &str, what: &str) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), target());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{msg}} [{{bar:20}}] {{human_pos}}/{{human_len}} {unit} {{rate}} eta {{eta}}"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key("rate", rate)
            .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress { bar }
    }

    /// A spinner with a running count, for work of unknown length.
    pub fn spinner(unit: &str, what: &str) -> Self {
        let bar = ProgressBar::with_draw_target(None, target());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{spinner}} {{msg}} {{human_pos}} {unit} {{rate}} {{elapsed}}"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_spinner())
            .with_key("rate", rate),
        );
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress { bar }
    }

    /// True when the bar draws (stderr is a terminal).
    pub fn visible(&self) -> bool {
        !self.bar.is_hidden()
    }

    pub fn set_position(&self, n: u64) {
        self.bar.set_position(n);
    }

    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
    }

    pub fn set_message(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }

    /// Prints a line above the bar (or plainly when hidden) without tearing it.
    pub fn println(&self, line: impl AsRef<str>) {
        if self.visible() {
            self.bar.println(line);
        } else {
            eprintln!("{}", line.as_ref());
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if !self.bar.is_finished() {
            self.bar.finish_and_clear();
        }
    }
}

/// Whole units per second, with k/M suffixes (indicatif's `per_sec` prints 4 decimals).
fn rate(state: &ProgressState, w: &mut dyn std::fmt::Write) {
    let r = state.per_sec();
    let _ = if r >= 1e6 {
        write!(w, "{:.1}M/s", r / 1e6)
    } else if r >= 1e4 {
        write!(w, "{:.0}k/s", r / 1e3)
    } else {
        write!(w, "{r:.0}/s")
    };
}

fn target() -> ProgressDrawTarget {
    if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr_with_hz(5)
    } else {
        ProgressDrawTarget::hidden()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_when_not_a_terminal() {
        // Test harness output is captured, never a terminal.
        if !std::io::stderr().is_terminal() {
            let p = Progress::new(10, "cycles", "run");
            assert!(!p.visible());
            p.inc(3);
            p.finish();
        }
    }
}
