//! Leaving a run: the session closed, so that the others see this process's token go now
//! rather than when Zenoh's lease runs out.

/// Close `session`. A failure is logged at debug level, not returned: the process is done
/// either way and nothing it wrote depends on it.
pub fn close(session: &zenoh::Session) {
    if let Err(e) = zenoh::Wait::wait(session.close()) {
        tracing::debug!("closing the session: {e}");
    }
}
