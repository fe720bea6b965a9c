//! `espm-post`: the command line. Parses arguments, calls one library function per
//! subcommand, and maps errors to the exit code in one place.

use clap::Parser;

fn main() {
    keep_freed_memory();
    die_of_a_closed_pipe();
    let cli = espm::cli::Cli::parse();
    if let Err(err) = espm::cli::run(cli) {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}

/// Keeps freed memory in the process for reuse. The dump pipeline frees and allocates
/// frame-sized buffers (megabytes) all the time; by default glibc maps each afresh and unmaps
/// it on free, so every reuse faults its pages in again (a third of the pipeline's kernel
/// time). Peak memory grows a little (55 to 63 MB on `benches/pipeline_vs_pandas.py`).
fn keep_freed_memory() {
    // SAFETY: mallopt only sets allocator parameters; called before any thread is spawned.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

/// Ends the process by SIGPIPE when the reader of its output goes away (`espm-post DUMPDIR |
/// head`), as Unix tools do, instead of panicking in `println!` (Rust ignores SIGPIPE, so the
/// write fails and the print panics). A run's files are swapped in as one set, so this ending
/// leaves the previous set whole, as a kill does (tests/output_set.rs).
fn die_of_a_closed_pipe() {
    // SAFETY: restores the default disposition of one signal before any thread is spawned.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
