//! Why a long command ends early: Ctrl-C, SIGTERM (`kill`, Slurm's `scancel` and time limit),
//! or its progress output closing (`… 2>&1 | head`). Each way training checkpoints at the next
//! batch boundary, and the command exits with the Unix status of that signal: 130 (128 +
//! SIGINT), 143 (128 + SIGTERM) or 141 (128 + SIGPIPE). Never 0, so
//! `nanou train … && nanou export …` does not carry on with an unfinished model.

use std::fmt::Arguments;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use anyhow::Context;
use nanou_train::TrainSummary;

use crate::console::Closed;

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
static OUTPUT_CLOSED: AtomicBool = AtomicBool::new(false);
static TERMINATED: AtomicBool = AtomicBool::new(false);
/// Set while a training loop runs, which can checkpoint and stop at a batch boundary.
static TRAINING: AtomicBool = AtomicBool::new(false);

/// Marks the training loop's span: inside it SIGTERM asks for a checkpoint and a stop;
/// outside it (loading, scoring, writing reports) SIGTERM ends the process at once, as a
/// scheduler's cancel expects.
pub fn while_training<T>(train: impl FnOnce() -> T) -> T {
    TRAINING.store(true, Ordering::SeqCst);
    let out = train();
    TRAINING.store(false, Ordering::SeqCst);
    out
}

/// The process-wide stop flag. The first call installs the signal handlers: a first Ctrl-C or
/// SIGTERM during training sets the flag, a second one, or one outside training, exits at once
/// (130 or 143).
pub fn flag() -> anyhow::Result<Arc<AtomicBool>> {
    if let Some(f) = STOP.get() {
        return Ok(f.clone());
    }
    let f = Arc::new(AtomicBool::new(false));
    let handler_flag = f.clone();
    ctrlc::set_handler(move || {
        // Outside a training loop (exporting, scoring, writing the report) no batch boundary
        // is coming: stop at once, as SIGTERM does there. Outputs are renamed into place whole,
        // so none is left half-written; before, the command ran on and exited 0.
        if handler_flag.swap(true, Ordering::SeqCst) || !TRAINING.load(Ordering::SeqCst) {
            let _ = crate::console::err(format_args!("\ninterrupted"));
            std::process::exit(130);
        }
        let _ = crate::console::err(format_args!("\ninterrupt: saving a checkpoint at the next batch boundary (Ctrl-C again to abort)"));
    })
    .context("installing the Ctrl-C handler")?;
    let f = STOP.get_or_init(|| f).clone();
    #[cfg(unix)]
    sigterm::install()?;
    Ok(f)
}

/// SIGTERM, handled like Ctrl-C while training (ctrlc cannot say which signal came, and the
/// exit status must).
#[cfg(unix)]
mod sigterm {
    use super::{STOP, TERMINATED, TRAINING};
    use std::sync::atomic::Ordering;

    const NOTICE: &[u8] = b"\nterminated: saving a checkpoint at the next batch boundary (a second SIGTERM aborts)\n";
    /// A second SIGTERM this soon after the first is the same request delivered twice (Slurm
    /// signals every process of a job, and `nanou cv` forwards its own), not an abort.
    const SAME_REQUEST_NS: i64 = 2_000_000_000;
    /// When the first SIGTERM came (monotonic ns, never 0), or 0 before it.
    static FIRST_AT: std::sync::atomic::AtomicI64 = std::sync::atomic::AtomicI64::new(0);

    fn monotonic_ns() -> i64 {
        let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: `clock_gettime` is async-signal-safe and writes only `t`.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
        (t.tv_sec * 1_000_000_000 + t.tv_nsec).max(1)
    }

    /// Only async-signal-safe work: atomics, `clock_gettime(2)`, `write(2)` and `_exit(2)`.
    extern "C" fn on_term(_: libc::c_int) {
        let now = monotonic_ns();
        // One atomic decides which signal is the first, even if two land on two threads at once.
        if let Err(first) = FIRST_AT.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
            if now - first < SAME_REQUEST_NS {
                return;
            }
            // SAFETY: `_exit` is async-signal-safe.
            unsafe { libc::_exit(143) };
        }
        TERMINATED.store(true, Ordering::SeqCst);
        if !TRAINING.load(Ordering::SeqCst) {
            // SAFETY: as above.
            unsafe { libc::_exit(143) };
        }
        if let Some(flag) = STOP.get() {
            flag.store(true, Ordering::SeqCst);
        }
        // SAFETY: `write` is async-signal-safe; the buffer is a static.
        let _ = unsafe { libc::write(2, NOTICE.as_ptr().cast(), NOTICE.len()) };
    }

    pub(super) fn install() -> anyhow::Result<()> {
        // SAFETY: a zeroed sigaction is a valid empty one; the handler only does
        // async-signal-safe work.
        let ok = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_term as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(libc::SIGTERM, &action, std::ptr::null_mut()) == 0
        };
        anyhow::ensure!(ok, "installing the SIGTERM handler: {}", std::io::Error::last_os_error());
        Ok(())
    }
}

/// Whether the stop came from SIGTERM (which, unlike a terminal's Ctrl-C, reaches only the
/// process it was sent to).
pub fn terminated() -> bool {
    TERMINATED.load(Ordering::SeqCst)
}

/// Writes a progress line to stderr; if stderr is gone, asks the run to stop (it checkpoints
/// first) instead of panicking or losing the epoch.
pub fn progress(flag: &AtomicBool, args: Arguments<'_>) {
    if crate::console::err(args).is_err() {
        output_closed(flag);
    }
}

/// Records that the output went away and requests the stop.
pub fn output_closed(flag: &AtomicBool) {
    OUTPUT_CLOSED.store(true, Ordering::SeqCst);
    flag.store(true, Ordering::SeqCst);
}

/// Ctrl-C or SIGTERM stopped the command; the message says how to continue.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted: {}", self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The error a stopped command ends with: [`Closed`] if its output went away, else
/// [`Interrupted`] with `how_to_continue`.
pub fn stopped(how_to_continue: String) -> anyhow::Error {
    if OUTPUT_CLOSED.load(Ordering::SeqCst) { Closed.into() } else { Interrupted(how_to_continue).into() }
}

/// The exit status of a failed command: 141 after a closed output (and nothing printed),
/// 143 after SIGTERM, 130 after Ctrl-C, 1 otherwise.
pub fn exit_status(err: &anyhow::Error) -> u8 {
    if err.chain().any(|e| e.is::<Closed>()) {
        141
    } else if err.chain().any(|e| e.is::<Interrupted>()) {
        if terminated() { 143 } else { 130 }
    } else {
        1
    }
}

/// Why a run that returned did not produce a model, if it did not: it was stopped (Ctrl-C or
/// a closed output; its checkpoint is saved), or no epoch finished, so there is no
/// `best.ckpt` to report as done.
pub fn unfinished(summary: &TrainSummary, how_to_continue: &str) -> Option<anyhow::Error> {
    // A stop that came during the last batch finds the loop already done: it still stops the
    // command, before scoring or the next phase.
    let stop_requested = STOP.get().is_some_and(|f| f.load(Ordering::SeqCst));
    if summary.interrupted || stop_requested {
        return Some(stopped(format!("checkpoint saved in {}; {how_to_continue}", summary.last_checkpoint.display())));
    }
    if !summary.best_checkpoint.is_file() {
        return Some(anyhow::anyhow!(
            "no epoch finished ({} done): nothing was written to {}",
            summary.epochs_done,
            summary.best_checkpoint.display()
        ));
    }
    None
}
