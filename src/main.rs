//! `espm-post`: the command line. Parses arguments, calls one library function per
//! subcommand, and maps errors to the exit code in one place.

use clap::Parser;

fn main() {
    keep_freed_memory();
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
