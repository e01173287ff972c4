//! A process-wide stop flag set by Ctrl-C (SIGINT) or SIGTERM.
//!
//! A runner polls the flag each tick and ends the run normally, so the log is
//! finalised (DESIGN §8). A second signal, when the first went unheeded, exits the
//! process at once with status 130; chunks already written stay readable.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use super::LogError;

static FLAG: Mutex<Option<Arc<AtomicBool>>> = Mutex::new(None);

/// Installs the handler on the first call; every call returns the same flag.
pub fn install_interrupt_flag() -> Result<Arc<AtomicBool>, LogError> {
    let mut slot = FLAG.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(flag) = slot.as_ref() {
        return Ok(Arc::clone(flag));
    }
    let flag = Arc::new(AtomicBool::new(false));
    let handler_flag = Arc::clone(&flag);
    ctrlc::set_handler(move || {
        if handler_flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })
    .map_err(|err| LogError::Interrupt(err.to_string()))?;
    *slot = Some(Arc::clone(&flag));
    Ok(flag)
}
