//! The no_std proof and the probe behind BENCHMARKS.md's "on the robot"
//! table.
//!
//! Built with `cargo build -p twmr-nostd-check --profile nostd` (panic =
//! "abort"), this binary is `#![no_std]` + `#![no_main]` with its own panic
//! handler: it links `core`, `twmr-core` without its `std` feature, `libm`,
//! and the C library for `main`, `write` and `abort` only. If twmr-core or a
//! dependency used std or alloc, it would not compile (no `std` crate, no
//! global allocator); CI also checks with `nm` that no `std::` symbol and no
//! `__rust_alloc` is in it. In the ordinary (unwinding) profiles, as under
//! `cargo clippy --workspace`, or with the `std` feature (twmr-core with std,
//! for the default build's figures), it is an ordinary std program with the
//! same behaviour.
//!
//! - no argument: each controller runs the paper scenario (21 s) in closed
//!   loop, following the trapezoid (50) (rows `pfc`, ...), then the same
//!   motion as compile-time knots with a yaw profile (rows `pfc/samples`,
//!   ...), then the trapezoid with the pitch from a raw IMU, ticked by
//!   `Controller::tick_imu` (rows `pfc/imu`, ...); prints its state size,
//!   the stack high-water of its ticks (the most over every tick of the
//!   run, which includes ticks that recompute the PFC's gains, and that of
//!   the last, ordinary tick) and the RMS position error; exits non-zero if
//!   a controller fails or the robot falls, or if a controller's RMS error
//!   from the sampled command or on the IMU exceeds 5 cm (they track within
//!   a few cm; a command not followed would be metres off; the cascade does
//!   not track even the trapezoid, see BENCHMARKS.md, and is excepted).
//! - `tick RUN N`: only `N` ticks of the run `RUN` (`pfc`, `cascade`, `lqr`,
//!   `mpc`, or one of them with `/samples` or `/imu`), for callgrind's
//!   instruction counts.
#![cfg_attr(all(panic = "abort", not(feature = "std")), no_std)]
#![cfg_attr(all(panic = "abort", not(feature = "std")), no_main)]

use core::fmt::Write as _;
use twmr_nostd_check::{
    kind_named, kinds, stack_high_water, state_size, Command, Kind, PaperRun, PAINT_BYTES,
};

// The C library: the start-up code that calls `main`, and `write`, `abort`,
// `memcpy`, `memset` (no_std links no default libraries).
#[link(name = "c")]
extern "C" {
    fn write(fd: i32, buf: *const u8, count: usize) -> isize;
}

/// A line buffer written to stdout (no heap for formatting).
struct Line {
    buf: [u8; 256],
    len: usize,
}

impl Line {
    const fn new() -> Self {
        Self {
            buf: [0; 256],
            len: 0,
        }
    }
    fn flush(&mut self) {
        // SAFETY: `buf[..len]` is initialized; fd 1 is stdout.
        let _ = unsafe { write(1, self.buf.as_ptr(), self.len) };
        self.len = 0;
    }
}

impl core::fmt::Write for Line {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let b = s.as_bytes();
        let end = self.len + b.len();
        if end > self.buf.len() {
            return Err(core::fmt::Error);
        }
        self.buf[self.len..end].copy_from_slice(b);
        self.len = end;
        Ok(())
    }
}

/// Ticks of the paper scenario: 1 s hold + 20 s at 1 kHz.
const PAPER_TICKS: usize = 21_000;

fn parse(s: &[u8]) -> Option<usize> {
    if s.is_empty() {
        return None;
    }
    s.iter().try_fold(0usize, |n, &c| {
        c.is_ascii_digit()
            .then(|| n.checked_mul(10)?.checked_add(usize::from(c - b'0')))
            .flatten()
    })
}

/// The run named `name` (`pfc`, `pfc/samples`, ...).
fn run_named(name: &[u8]) -> Option<(Kind, Command)> {
    Command::ALL.into_iter().find_map(|c| {
        let stem = name.strip_suffix(c.suffix().as_bytes())?;
        Some((kind_named(stem)?, c))
    })
}

fn ticks_only(kind: Kind, command: Command, n: usize) -> i32 {
    let Ok(mut run) = PaperRun::new(kind, command) else {
        return 2;
    };
    for _ in 0..n {
        let tau = run.tick();
        run.advance(&tau);
    }
    i32::from(!run.x[2].is_finite())
}

fn report() -> i32 {
    let mut out = Line::new();
    let mut failed = 0;
    let _ = writeln!(
        out,
        "{:<16} {:>12} {:>16} {:>16} {:>12}  upright",
        "kind", "state bytes", "stack max bytes", "stack last tick", "rms error m"
    );
    out.flush();
    for (command, kind) in Command::ALL
        .into_iter()
        .flat_map(|c| kinds().map(move |k| (c, k)))
    {
        let Ok(mut run) = PaperRun::new(kind, command) else {
            let _ = writeln!(
                out,
                "{}{}: could not be built",
                kind.name(),
                command.suffix()
            );
            out.flush();
            failed += 1;
            continue;
        };
        let (mut stack, mut last) = (0, 0);
        let mut upright = true;
        for _ in 0..PAPER_TICKS {
            let (bytes, tau) = stack_high_water(|| run.tick());
            stack = stack.max(bytes);
            last = bytes;
            run.advance(&tau);
            // The simulator's fall test: 75 degrees, or NaN.
            let pitch = run.x[2];
            if pitch.is_nan() || pitch.abs() > 75f64 * core::f64::consts::PI / 180.0 {
                upright = false;
                break;
            }
        }
        // The sampled command is tracked (the cascade does not track even
        // the trapezoid: about 2.8 m RMS).
        let tracks = command == Command::Paper || kind == Kind::Cascade || run.rms() < 0.05;
        // One field, `pfc/samples`, padded to 16 columns.
        let pad = 16usize.saturating_sub(kind.name().len() + command.suffix().len());
        let _ = writeln!(
            out,
            "{}{}{:pad$} {:>12} {:>16} {:>16} {:>12.6}  {}",
            kind.name(),
            command.suffix(),
            "",
            state_size(kind),
            stack,
            last,
            run.rms(),
            upright
        );
        out.flush();
        // A probe that reached the end of the painted stack measured nothing.
        if stack >= PAINT_BYTES {
            let _ = writeln!(out, "stack probe saturated: raise PAINT_BYTES");
            out.flush();
        }
        failed += i32::from(!upright || !tracks || stack >= PAINT_BYTES);
    }
    failed
}

fn run(args: &[&[u8]]) -> i32 {
    match args {
        [] => report(),
        [b"tick", name, n] => match (run_named(name), parse(n)) {
            (Some((k, c)), Some(n)) => ticks_only(k, c, n),
            _ => 64,
        },
        _ => 64,
    }
}

#[cfg(all(panic = "abort", not(feature = "std")))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn abort() -> !;
    }
    // SAFETY: the C library's abort never returns.
    unsafe { abort() }
}

/// # Safety
/// Called by the C runtime with `argc` valid C strings in `argv`.
#[cfg(all(panic = "abort", not(feature = "std")))]
#[no_mangle]
pub unsafe extern "C" fn main(argc: i32, argv: *const *const core::ffi::c_char) -> i32 {
    let mut args: [&[u8]; 3] = [&[]; 3];
    let n = usize::try_from(argc).unwrap_or(0).saturating_sub(1);
    if n > args.len() {
        return 64;
    }
    for (i, a) in args.iter_mut().enumerate().take(n) {
        // SAFETY: the C runtime passes argc valid, NUL-terminated strings.
        *a = unsafe { core::ffi::CStr::from_ptr(*argv.add(i + 1)) }.to_bytes();
    }
    run(&args[..n])
}

#[cfg(not(all(panic = "abort", not(feature = "std"))))]
fn main() {
    let args: Vec<Vec<u8>> = std::env::args_os()
        .skip(1)
        .map(|a| a.into_encoded_bytes())
        .collect();
    let refs: Vec<&[u8]> = args.iter().map(Vec::as_slice).collect();
    std::process::exit(run(&refs));
}
