//! Printing to stdout that ends quietly on a closed pipe.
//!
//! `println!` panics when stdout is a pipe whose reader has gone (e.g.
//! `fit2ear eval-trajectory EST GT | head -3`), since Rust ignores SIGPIPE.
//! [`outln!`] and [`out!`] print the same text, but a closed pipe ends the
//! process with status 141, as SIGPIPE would for a C tool (the files a
//! subcommand writes are each written atomically, so none is left half
//! written), and any other write error with a message and status 1.

use std::io::{ErrorKind, Write};

/// Writes `args` to stdout; on failure ends the process (see the module).
pub fn write(args: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        if e.kind() == ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// `print!` that ends quietly on a closed pipe.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!($($arg)*))
    };
}

/// `println!` that ends quietly on a closed pipe.
macro_rules! outln {
    () => {
        $crate::stdout::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
