//! Lines for the user on stdout. A closed pipe (`enclose check CONFIG | head`) is not an
//! error: what no longer fits is dropped, never a panic (`println!` panics on it).

/// Write one line to stdout, ignoring a closed pipe.
pub fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
}

/// `println!` that ignores a closed pipe: `say!("{x} agents")`.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say::say(&format!($($arg)*))
    };
}
