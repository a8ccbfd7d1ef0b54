//! The exit codes of every enclose binary, written down once.
//!
//! Each binary's `main` maps its outcome to one [`Exit`] (the only place it decides a code),
//! and a process that starts another reads the child's code back through [`Exit::of_code`].
//! Nothing here does I/O.

/// What a process came to, as its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Exit {
    /// `0`: the verdict is pass (the monitor, `enclose run`, `replay`; `campaign`: every run
    /// passed); any other process did all it was asked.
    Success,
    /// `1`: the verdict is fail (the monitor, `enclose run`, `replay`; `campaign`: a run
    /// failed its verdict); a process without a verdict did not do its part (a world whose
    /// agents never came, an agent with an id out of range, `enclose agents` when one of its
    /// agents did not end well, the fuzzer when a decoder failed, the benchmark on an error).
    Failure,
    /// `2`: a bad config or bad usage: nothing was run (clap exits with this code too).
    Usage,
    /// `3`: the run could not be carried out: a process failed to start or failed,
    /// `--timeout` passed, the monitor could not watch, a launcher subcommand met an error.
    RunError,
    /// `130`: interrupted by Ctrl-C (or SIGTERM, or `q` in the terminal view); every child
    /// was stopped.
    Interrupted,
}

impl Exit {
    /// Every code, in order.
    pub const ALL: [Exit; 5] = [
        Exit::Success,
        Exit::Failure,
        Exit::Usage,
        Exit::RunError,
        Exit::Interrupted,
    ];

    /// The code itself.
    pub const fn code(self) -> u8 {
        match self {
            Exit::Success => 0,
            Exit::Failure => 1,
            Exit::Usage => 2,
            Exit::RunError => 3,
            Exit::Interrupted => 130,
        }
    }

    /// A child's exit code read back: `None` when it ended by a signal (no code) or with a
    /// code that is none of ours (a panic's 101, say).
    pub fn of_code(code: Option<i32>) -> Option<Exit> {
        let code = code?;
        Exit::ALL.into_iter().find(|e| i32::from(e.code()) == code)
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(exit: Exit) -> Self {
        std::process::ExitCode::from(exit.code())
    }
}

/// An error that is the user's to mend (a bad config, a bad argument), and so exits with
/// [`Exit::Usage`]; any other error of a run exits with [`Exit::RunError`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_read_back_as_themselves() {
        for e in Exit::ALL {
            assert_eq!(Exit::of_code(Some(i32::from(e.code()))), Some(e));
        }
        let codes: Vec<u8> = Exit::ALL.iter().map(|e| e.code()).collect();
        assert_eq!(codes, [0, 1, 2, 3, 130]);
        assert_eq!(Exit::of_code(None), None);
        assert_eq!(Exit::of_code(Some(101)), None);
        assert_eq!(Exit::of_code(Some(-1)), None);
    }
}
