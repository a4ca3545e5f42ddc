//! `guider`: area and object intent of a teleoperator, from the command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    guider::cli::main()
}

/// An allocation the system refuses is a one-line error and exit code 2 (issue 17, item 2),
/// not Rust's default `memory allocation of N bytes failed` and an abort (SIGABRT, a core
/// file, and lost buffered output). The standard library has no stable hook for this
/// (`std::alloc::set_alloc_error_hook` is unstable), so the binary's allocator is the system's
/// with the failure path replaced. Only the binary installs it: a program embedding the library
/// keeps its own allocator.
mod exit_on_oom {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::io::Write;

    struct ExitOnOom;

    #[global_allocator]
    static ALLOCATOR: ExitOnOom = ExitOnOom;

    /// Prints the message without allocating (the size is formatted into a stack buffer and
    /// stderr is unbuffered), then exits with code 2; `exit` runs no destructors, so nothing
    /// allocates on the way out.
    #[cold]
    fn out_of_memory(size: usize) -> ! {
        let mut digits = [0u8; 20];
        let mut n = size;
        let mut i = digits.len();
        loop {
            i -= 1;
            digits[i] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                break;
            }
        }
        let mut err = std::io::stderr().lock();
        let _ = err.write_all(b"error: out of memory: the system refused ");
        let _ = err.write_all(&digits[i..]);
        let _ = err.write_all(
            b" bytes; the input or config asks for more than this machine (or its memory limit) has\n",
        );
        std::process::exit(2)
    }

    // SAFETY: every method forwards to `System` with the same arguments and returns what it
    // returns; only a null result (an allocation failure) is diverted to `out_of_memory`,
    // which never returns.
    #[allow(unsafe_code)]
    unsafe impl GlobalAlloc for ExitOnOom {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            // SAFETY: the caller's contract for `alloc` is passed on unchanged.
            let p = unsafe { System.alloc(layout) };
            if p.is_null() {
                out_of_memory(layout.size());
            }
            p
        }

        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            // SAFETY: as for `alloc`.
            let p = unsafe { System.alloc_zeroed(layout) };
            if p.is_null() {
                out_of_memory(layout.size());
            }
            p
        }

        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: `ptr` was allocated by `System` through this allocator with `layout`.
            unsafe { System.dealloc(ptr, layout) }
        }

        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            // SAFETY: as for `dealloc`, and the caller's contract for `realloc`.
            let p = unsafe { System.realloc(ptr, layout, new_size) };
            if p.is_null() {
                out_of_memory(new_size);
            }
            p
        }
    }
}
