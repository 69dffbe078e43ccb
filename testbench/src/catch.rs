//! An engine's panic during lockstep, caught as a finding: [`catch`] runs one engine's step
//! and turns its panic into the panic's message and location. The panic hook stays quiet for
//! caught panics, so the finding is reported once, as a divergence is, not as a crash.

use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    /// Nesting depth of [`catch`] on this thread (> 0: the hook records instead of printing).
    static CATCHING: Cell<u32> = const { Cell::new(0) };
    /// The message and location of the last caught panic.
    static CAUGHT: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Runs `f`; a panic in it is returned as `Err("message at file:line")`.
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_hook();
    CATCHING.with(|c| c.set(c.get() + 1));
    let r = panic::catch_unwind(AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(c.get() - 1));
    r.map_err(|payload| {
        CAUGHT
            .with(|c| c.borrow_mut().take())
            .unwrap_or_else(|| payload_text(&*payload))
    })
}

/// Wraps the process's panic hook once: on a thread inside [`catch`] it only records the
/// panic; elsewhere the previous hook (the CLI's, or the default) runs as before.
fn install_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if CATCHING.with(|c| c.get()) == 0 {
                return previous(info);
            }
            let at = info
                .location()
                .map(|l| format!(" at {}:{}", l.file(), l.line()))
                .unwrap_or_default();
            let text = format!("{}{at}", payload_text(info.payload()));
            CAUGHT.with(|c| *c.borrow_mut() = Some(text));
        }));
    });
}

fn payload_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_its_message_and_location() {
        assert_eq!(catch(|| 7), Ok(7));
        let e = catch(|| -> u32 { panic!("boom {}", 3) }).unwrap_err();
        assert!(e.starts_with("boom 3 at "), "{e}");
        assert!(e.contains("catch.rs:"), "{e}");
    }
}
