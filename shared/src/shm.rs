//! The shared memory every run lives in (`/dev/shm`): how much of it is free, how much a trial
//! needs, and the one message for a full one.
//!
//! A full `/dev/shm` does not fail when a service is created: the first write into a page that
//! cannot be backed raises SIGBUS in whichever process touches it (the orchestrator itself, a
//! child while it starts, or a child mid-run). So the orchestrator checks the free space before a trial starts,
//! names a child's SIGBUS for what it is, and reports its own SIGBUS before it exits.

use std::ffi::CStr;

/// Where iceoryx2 keeps its shared memory on Linux.
pub const SHM_DIR: &str = "/dev/shm";
const SHM_DIR_C: &CStr = c"/dev/shm";

/// Bytes a trial of a map with `cells` cost cells needs in `/dev/shm` (a bound with margin:
/// measured peaks 352 KiB for campus, 2,752 cells, and 2.7 MiB for Berlin, 65,536 cells).
pub fn trial_needs(cells: usize) -> u64 {
    256 * 1024 + 64 * cells as u64
}

/// Bytes the active selection adds to a trial's need (`--select disagreement|max-regret`):
/// `samples` weight vectors of `cells + prims` weights travel twice, out of the learner in
/// `SAMPLE`'s response and into the planner in `PLAN_BATCH`'s request, and `samples ×
/// candidates` paths come back (each bounded by `4 √cells` vertices); slices grow by powers of
/// two. 0 without samples.
pub fn selection_needs(cells: usize, prims: usize, samples: usize, candidates: usize) -> u64 {
    if samples == 0 {
        return 0;
    }
    let weights = 8 * (samples * (cells + prims)) as u64;
    let path = 12 + 16 * (cells as f64).sqrt().ceil() as u64;
    let paths = (samples * candidates) as u64 * path;
    2 * weights.next_power_of_two() + paths.next_power_of_two()
}

/// Bytes free in `/dev/shm` for this process, or `None` where it cannot be read.
pub fn free_bytes() -> Option<u64> {
    // SAFETY: statfs(2) writes into a zeroed struct of the right type; the path is a valid C
    // string.
    unsafe {
        let mut st: libc::statfs = std::mem::zeroed();
        if libc::statfs(SHM_DIR_C.as_ptr(), &mut st) != 0 {
            return None;
        }
        Some(st.f_bavail as u64 * st.f_bsize as u64)
    }
}

/// `"shared memory is full (0.2 MiB free in /dev/shm)"`.
pub fn full_message(free: u64) -> String {
    format!(
        "shared memory is full ({} MiB free in {SHM_DIR})",
        mib_text(free)
    )
}

fn mib_text(bytes: u64) -> String {
    format!("{:.1}", bytes as f64 / (1u64 << 20) as f64)
}

/// `Err` with `full_message` and what the trial needs when `/dev/shm` has less free than a
/// trial on `cells` cells needs; `Ok` when there is room or the space cannot be read.
pub fn check_room(cells: usize) -> Result<(), String> {
    check_room_with(cells, 0)
}

/// [`check_room`] for a trial that needs `extra` bytes more (its active selection's messages,
/// [`selection_needs`]).
pub fn check_room_with(cells: usize, extra: u64) -> Result<(), String> {
    let need = trial_needs(cells) + extra;
    match free_bytes() {
        Some(free) if free < need => Err(format!(
            "{}; a trial on this map needs about {} MiB: free some, or give the container a larger /dev/shm",
            full_message(free),
            mib_text(need)
        )),
        _ => Ok(()),
    }
}

/// For an error about a child that died of `signal`: the diagnosis of a SIGBUS when
/// `/dev/shm` is (nearly) full, else `None`.
pub fn explain_signal(signal: Option<i32>) -> Option<String> {
    if signal != Some(libc::SIGBUS) {
        return None;
    }
    let free = free_bytes()?;
    Some(if free < trial_needs(0) {
        full_message(free)
    } else {
        format!(
            "SIGBUS is what a write into a full /dev/shm raises; {} MiB free there now",
            mib_text(free)
        )
    })
}

/// Makes a SIGBUS of this process end it with one line, `error: shared memory is full (N MiB
/// free in /dev/shm) …`, and exit code `exit_code`, instead of a bare "Bus error". For the
/// orchestrator, whose saved state survives it.
pub fn report_own_sigbus(exit_code: i32) {
    EXIT_CODE.store(exit_code, std::sync::atomic::Ordering::Relaxed);
    // SAFETY: installs a handler that only calls async-signal-safe functions (statfs, write,
    // _exit) and formats into a stack buffer.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigbus as *const () as libc::sighandler_t;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut());
    }
}

static EXIT_CODE: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(3);

extern "C" fn on_sigbus(_signal: libc::c_int) {
    let mut buf = [0u8; 256];
    let mut at = 0;
    let mut put = |bytes: &[u8]| {
        for &b in bytes {
            if at < buf.len() {
                buf[at] = b;
                at += 1;
            }
        }
    };
    put(b"error: shared memory is full (");
    // SAFETY: statfs(2) is a system call; the struct is ours and zeroed.
    let free = unsafe {
        let mut st: libc::statfs = std::mem::zeroed();
        (libc::statfs(SHM_DIR_C.as_ptr(), &mut st) == 0)
            .then(|| st.f_bavail as u64 * st.f_bsize as u64)
    };
    match free {
        Some(free) => {
            let tenths = free * 10 / (1 << 20);
            let mut digits = [0u8; 20];
            let mut n = 0;
            let mut v = tenths / 10;
            loop {
                digits[n] = b'0' + (v % 10) as u8;
                n += 1;
                v /= 10;
                if v == 0 {
                    break;
                }
            }
            for i in (0..n).rev() {
                put(&[digits[i]]);
            }
            put(&[b'.', b'0' + (tenths % 10) as u8]);
            put(b" MiB free in /dev/shm)");
        }
        None => put(b"/dev/shm could not be read)"),
    }
    put(b": this process was stopped by SIGBUS writing into it; the state of every finished iteration is saved: free space in /dev/shm, then resume with --resume\n");
    // SAFETY: write(2) and _exit(2) are async-signal-safe; buf[..at] is initialised.
    unsafe {
        libc::write(2, buf.as_ptr().cast(), at);
        libc::_exit(EXIT_CODE.load(std::sync::atomic::Ordering::Relaxed));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The peak of one campus trial with `--select max-regret --query-pool 40 --samples 32`
    /// (the `du` of its run's files, polled every 0.1 s: 2,572 KiB).
    const MEASURED_SELECTION_PEAK: u64 = 2572 * 1024;

    #[test]
    fn the_message_names_the_free_space_in_mib() {
        assert_eq!(
            full_message(3 << 19),
            "shared memory is full (1.5 MiB free in /dev/shm)"
        );
        assert!(
            trial_needs(2752) > 352 * 1024,
            "campus peak measured 352 KiB"
        );
        assert!(
            trial_needs(65_536) > 2780 * 1024,
            "Berlin peak measured 2.7 MiB"
        );
        assert_eq!(selection_needs(2752, 7, 0, 40), 0);
        assert!(
            trial_needs(2752) + selection_needs(2752, 7, 32, 40) > MEASURED_SELECTION_PEAK,
            "campus peak with 32 samples and a pool of 40"
        );
    }

    #[test]
    fn only_sigbus_is_explained() {
        assert_eq!(explain_signal(Some(libc::SIGSEGV)), None);
        assert_eq!(explain_signal(None), None);
        if free_bytes().is_some() {
            assert!(explain_signal(Some(libc::SIGBUS)).is_some());
        }
    }
}

#[cfg(test)]
mod own_sigbus {
    /// The test runs itself again with this variable set; that process takes a SIGBUS.
    const CHILD: &str = "LFC_TEST_OWN_SIGBUS";

    #[test]
    fn a_sigbus_of_the_process_itself_ends_it_with_the_message_and_the_exit_code() {
        if std::env::var_os(CHILD).is_some() {
            super::report_own_sigbus(3);
            // SAFETY: raise(2) with a valid signal; the handler ends the process.
            unsafe { libc::raise(libc::SIGBUS) };
            unreachable!("the SIGBUS handler exits");
        }
        let exe = std::env::current_exe().expect("this test executable");
        let out = std::process::Command::new(exe)
            .args([
                "--exact",
                "shm::own_sigbus::a_sigbus_of_the_process_itself_ends_it_with_the_message_and_the_exit_code",
                "--nocapture",
            ])
            .env(CHILD, "1")
            .output()
            .expect("run the test again");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{err}");
        let line = err
            .lines()
            .find(|l| l.starts_with("error: shared memory is full ("))
            .unwrap_or_else(|| panic!("no message:\n{err}"));
        assert!(line.contains(" MiB free in /dev/shm)"), "{line}");
        assert!(line.contains("--resume"), "{line}");
    }
}
