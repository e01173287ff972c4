//! The controller's lifeline (DESIGN §8): a process-shared robust mutex in a
//! small shared-memory file of the namespace, held by the controller for as long
//! as it lives and waited on by a thread of the plant.
//!
//! Why a second liveness signal: iceoryx2 reads a killed node as dead once the
//! kernel has closed its files, and the kernel closes them after it has torn
//! down the process's memory, which takes about 1.3 ms for the humanoid
//! controller on this machine (more for a larger process): longer than two plant
//! periods at 2 kHz. A dying thread's robust futexes are released before its
//! memory is unmapped (the kernel walks the robust list when the thread lets go
//! of its address space), so a waiter on a robust mutex learns of the death with
//! no teardown in between. The lifeline carries no data; iceoryx2's node state
//! stays the judge for a controller that holds none (an older build, or a
//! machine without `/dev/shm`).
//!
//! The holder locks the mutex from a thread of its own, so the lock belongs to
//! the process's life and not to whichever thread uses or drops the endpoint (a
//! robust mutex is owned by a thread, and a thread that exits holding it counts
//! as dead). Each holder bumps a generation counter, so the watcher tells a dead
//! holder from the next one.

use std::cell::UnsafeCell;
use std::ffi::CString;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::IpcError;
use crate::service::Namespace;

/// `magic` of a lifeline whose mutex is initialised ("PLL2": the layout with the
/// watcher count).
const READY: u32 = 0x504c_4c32;
/// `magic` while one process initialises the mutex.
const INITIALIZING: u32 = 1;
/// How long the watcher blocks on the mutex before it looks at its stop flag.
const WATCH_SLICE: Duration = Duration::from_millis(20);
/// How often the watcher looks for a holder while there is none.
const IDLE_POLL: Duration = Duration::from_millis(1);
/// The bit the kernel sets in a robust futex word whose owner died
/// (`linux/futex.h`, Documentation/locking/robust-futex-ABI.rst).
const FUTEX_OWNER_DIED: u32 = 0x4000_0000;

/// The shared-memory layout (one per namespace).
#[repr(C)]
struct Shared {
    magic: AtomicU32,
    /// The pid of the live holder; 0 when there is none (released, or dead and
    /// seen dead).
    holder_pid: AtomicU32,
    /// How many holders have taken the lock so far.
    generation: AtomicU64,
    mutex: UnsafeCell<libc::pthread_mutex_t>,
    /// Watchers mapping the file now (a killed one is never taken off: the file
    /// then stays).
    watchers: AtomicU32,
}

/// One process's mapping of a namespace's lifeline.
struct Mapping {
    shared: *mut Shared,
    /// The shared-memory name, to remove the file when the last user leaves.
    name: CString,
}

// SAFETY: every field of `Shared` is an atomic or the process-shared mutex, which
// is made to be used from several threads and processes at once.
unsafe impl Send for Mapping {}
unsafe impl Sync for Mapping {}

impl Drop for Mapping {
    fn drop(&mut self) {
        // SAFETY: `shared` is the start of a mapping of exactly this size, made in `open`.
        unsafe { libc::munmap(self.shared.cast(), std::mem::size_of::<Shared>()) };
    }
}

fn os_error(what: &str) -> IpcError {
    IpcError::setup(what, std::io::Error::last_os_error())
}

impl Mapping {
    /// Maps (creating if needed) the lifeline of `role` in `ns` and initialises its
    /// mutex once, whichever process comes first.
    fn open(ns: &Namespace, role: Role) -> Result<Self, IpcError> {
        // Namespaces are [A-Za-z0-9_-]: a valid shm name, without a NUL.
        let Ok(name) = CString::new(format!("/poise.{}.{}", ns.as_str(), role.file())) else {
            return Err(IpcError::Namespace(ns.as_str().to_string()));
        };
        let size = std::mem::size_of::<Shared>();
        // SAFETY: a NUL-terminated name; the returned fd is checked and closed below.
        let fd = unsafe { libc::shm_open(name.as_ptr(), libc::O_RDWR | libc::O_CREAT | libc::O_CLOEXEC, 0o600) };
        if fd < 0 {
            return Err(os_error("lifeline file"));
        }
        let mut stat: libc::stat = unsafe { std::mem::zeroed() };
        // SAFETY: fd is open; stat is a valid out-pointer. A new file is zero-filled
        // by ftruncate; an existing one is left as it is.
        let sized = unsafe { libc::fstat(fd, &mut stat) } == 0
            && (stat.st_size as usize >= size || unsafe { libc::ftruncate(fd, size as libc::off_t) } == 0);
        let ptr = if sized {
            // SAFETY: fd is open and at least `size` long; the mapping is checked below.
            unsafe {
                libc::mmap(
                    std::ptr::null_mut(),
                    size,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_SHARED,
                    fd,
                    0,
                )
            }
        } else {
            libc::MAP_FAILED
        };
        let error = (ptr == libc::MAP_FAILED).then(|| os_error("lifeline mapping"));
        // SAFETY: fd is ours; the mapping stays valid after it is closed.
        unsafe { libc::close(fd) };
        if let Some(e) = error {
            return Err(e);
        }
        let mapping = Mapping {
            shared: ptr.cast(),
            name,
        };
        mapping.initialise()?;
        Ok(mapping)
    }

    fn shared(&self) -> &Shared {
        // SAFETY: the mapping lives as long as `self` and holds a `Shared`.
        unsafe { &*self.shared }
    }

    fn mutex(&self) -> *mut libc::pthread_mutex_t {
        self.shared().mutex.get()
    }

    fn initialise(&self) -> Result<(), IpcError> {
        let s = self.shared();
        match s
            .magic
            .compare_exchange(0, INITIALIZING, Ordering::AcqRel, Ordering::Acquire)
        {
            Ok(_) => {
                // SAFETY: only this process passed the exchange; attr is initialised
                // before use and destroyed after; the mutex memory is ours to set up.
                unsafe {
                    let mut attr: libc::pthread_mutexattr_t = std::mem::zeroed();
                    libc::pthread_mutexattr_init(&mut attr);
                    libc::pthread_mutexattr_setpshared(&mut attr, libc::PTHREAD_PROCESS_SHARED);
                    libc::pthread_mutexattr_setrobust(&mut attr, libc::PTHREAD_MUTEX_ROBUST);
                    libc::pthread_mutexattr_settype(&mut attr, libc::PTHREAD_MUTEX_ERRORCHECK);
                    let rc = libc::pthread_mutex_init(self.mutex(), &attr);
                    libc::pthread_mutexattr_destroy(&mut attr);
                    if rc != 0 {
                        s.magic.store(0, Ordering::Release);
                        return Err(IpcError::setup("lifeline mutex", std::io::Error::from_raw_os_error(rc)));
                    }
                }
                s.magic.store(READY, Ordering::Release);
                Ok(())
            }
            Err(READY) => Ok(()),
            Err(INITIALIZING) => {
                let start = Instant::now();
                while s.magic.load(Ordering::Acquire) != READY {
                    if start.elapsed() > Duration::from_millis(100) {
                        return Err(IpcError::setup(
                            "lifeline mutex",
                            "left half-initialised by another process",
                        ));
                    }
                    std::thread::sleep(Duration::from_micros(100));
                }
                Ok(())
            }
            Err(other) => Err(IpcError::setup("lifeline", format!("unknown layout {other:#x}"))),
        }
    }

    /// `pthread_mutex_timedlock` for `slice`: 0, EOWNERDEAD, ETIMEDOUT or another error.
    fn lock_for(&self, slice: Duration) -> i32 {
        let mut now = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: a valid out-pointer; CLOCK_REALTIME is the clock timedlock uses.
        unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut now) };
        let nanos = now.tv_nsec as u128 + slice.as_nanos();
        let until = libc::timespec {
            tv_sec: now.tv_sec + (nanos / 1_000_000_000) as libc::time_t,
            tv_nsec: (nanos % 1_000_000_000) as libc::c_long,
        };
        // SAFETY: the mutex was initialised (magic READY) and lives in our mapping.
        unsafe { libc::pthread_mutex_timedlock(self.mutex(), &until) }
    }

    /// Whether the kernel has marked the mutex's owner dead and no one has taken
    /// it since. glibc keeps the robust futex word first in `pthread_mutex_t`
    /// (`__data.__lock`, fixed by its ABI), and the kernel sets
    /// [`FUTEX_OWNER_DIED`] in it as the owner's thread exits, before anyone is
    /// woken: reading it sees a death without waiting for the watching thread to
    /// be scheduled, which on a busy 2-core machine can take a millisecond.
    fn owner_died(&self) -> bool {
        if !cfg!(all(target_os = "linux", target_env = "gnu")) {
            return false;
        }
        // SAFETY: the futex word is the mutex's first 4 bytes (see above), aligned,
        // and only ever changed atomically (by glibc and the kernel).
        let word = unsafe { &*(self.mutex() as *const AtomicU32) };
        word.load(Ordering::Acquire) & FUTEX_OWNER_DIED != 0
    }

    /// Removes the file (mappings stay valid): done by the last of a holder leaving
    /// gracefully with no watcher and a watcher leaving with no live holder, so
    /// that a namespace leaves nothing in `/dev/shm` behind it. A process that
    /// opens the name in that instant keeps a file nobody else sees: its peer then
    /// judges it by its node alone.
    fn unlink(&self) {
        // SAFETY: a NUL-terminated name; failure (already gone) is harmless.
        unsafe { libc::shm_unlink(self.name.as_ptr()) };
    }

    /// Takes a lock left by a dead owner back into use.
    fn recover(&self) {
        // SAFETY: called by the thread that just got EOWNERDEAD, which owns the mutex.
        unsafe { libc::pthread_mutex_consistent(self.mutex()) };
    }

    fn unlock(&self) {
        // SAFETY: called only by the thread that holds the lock.
        unsafe { libc::pthread_mutex_unlock(self.mutex()) };
    }
}

/// Whose lifeline: one process of each role holds its namespace's at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The controller's, watched by the plant (its death is a fault to act on).
    Controller,
    /// The plant's: held only so that a second plant of the namespace is refused
    /// (two plants would read each other's commands and both 'survive').
    Plant,
}

impl Role {
    fn file(self) -> &'static str {
        match self {
            Role::Controller => "lifeline",
            Role::Plant => "plant-lifeline",
        }
    }

    /// "controller" or "plant", for messages.
    pub fn name(self) -> &'static str {
        match self {
            Role::Controller => "controller",
            Role::Plant => "plant",
        }
    }
}

/// The holder's side: a process holds its role's lifeline of the namespace from a
/// thread of its own until it is dropped (or the process dies).
pub struct Lifeline {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Lifeline {
    /// Takes the controller's lifeline of `ns`, waiting up to `timeout` for a live
    /// holder to let go: [`IpcError::Occupied`] when another live controller holds it
    /// past the timeout.
    pub fn hold(ns: &Namespace, timeout: Duration) -> Result<Self, IpcError> {
        Self::hold_as(ns, Role::Controller, timeout)
    }

    /// Takes the lifeline of `role` in `ns` ([`Self::hold`] for any role). A holder
    /// that died leaves it to the next at once (the robust mutex's EOWNERDEAD).
    pub fn hold_as(ns: &Namespace, role: Role, timeout: Duration) -> Result<Self, IpcError> {
        let mapping = Mapping::open(ns, role)?;
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel::<Result<(), IpcError>>();
        let thread_stop = stop.clone();
        let namespace = ns.as_str().to_string();
        let thread = std::thread::Builder::new()
            .name("poise-lifeline".into())
            .spawn(move || {
                let deadline = Instant::now() + timeout;
                loop {
                    match mapping.lock_for(WATCH_SLICE) {
                        0 => break,
                        libc::EOWNERDEAD => {
                            // The last holder died and no plant saw it: the lock is ours.
                            mapping.recover();
                            break;
                        }
                        libc::ETIMEDOUT if Instant::now() < deadline => {}
                        rc => {
                            let error = if rc == libc::ETIMEDOUT {
                                IpcError::Occupied {
                                    namespace,
                                    role: role.name(),
                                    pid: mapping.shared().holder_pid.load(Ordering::Acquire),
                                }
                            } else {
                                IpcError::setup("controller lifeline", std::io::Error::from_raw_os_error(rc))
                            };
                            let _ = tx.send(Err(error));
                            return;
                        }
                    }
                }
                let s = mapping.shared();
                s.generation.fetch_add(1, Ordering::AcqRel);
                s.holder_pid.store(std::process::id(), Ordering::Release);
                let _ = tx.send(Ok(()));
                while !thread_stop.load(Ordering::Acquire) {
                    std::thread::park_timeout(Duration::from_millis(200));
                }
                // A graceful exit: no holder any more, then the lock, then the file
                // if no plant watches it.
                s.holder_pid.store(0, Ordering::Release);
                mapping.unlock();
                if s.watchers.load(Ordering::Acquire) == 0 {
                    mapping.unlink();
                }
            })
            .map_err(|e| IpcError::setup("lifeline thread", e))?;
        let held = rx
            .recv()
            .unwrap_or_else(|_| Err(IpcError::setup("controller lifeline", "the holding thread ended")));
        let lifeline = Lifeline {
            stop,
            thread: Some(thread),
        };
        held.map(|()| lifeline)
    }
}

impl Drop for Lifeline {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

/// What the lifeline says of the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Holder {
    /// No controller holds it (none yet, or the last left gracefully): iceoryx2
    /// has to judge.
    None,
    /// A live process holds it.
    Alive,
    /// The last holder died holding it.
    Dead,
}

/// The watcher's side: a thread blocks on the lifeline while a controller holds
/// it; when the holder dies it records the death and wakes [`Self::event_fd`].
pub struct LifelineWatch {
    mapping: Arc<Mapping>,
    /// The generation of the last holder seen dead (0: none).
    died: Arc<AtomicU64>,
    event: i32,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LifelineWatch {
    /// Maps the lifeline of `ns` and starts the watching thread.
    pub fn start(ns: &Namespace) -> Result<Self, IpcError> {
        let mapping = Arc::new(Mapping::open(ns, Role::Controller)?);
        // SAFETY: plain eventfd creation; the fd is checked and owned by the watch.
        let event = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        if event < 0 {
            return Err(os_error("lifeline event"));
        }
        let died = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (m, d, s) = (mapping.clone(), died.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("poise-lifeline-watch".into())
            .spawn(move || watch(&m, &d, &s, event))
            .map_err(|e| {
                // SAFETY: our fd, not yet shared.
                unsafe { libc::close(event) };
                IpcError::setup("lifeline watch thread", e)
            })?;
        mapping.shared().watchers.fetch_add(1, Ordering::AcqRel);
        Ok(Self {
            mapping,
            died,
            event,
            stop,
            thread: Some(thread),
        })
    }

    /// The controller as the lifeline sees it now: a few atomic loads, no system
    /// call. A death reads as such from the moment the kernel marks the mutex,
    /// before the watching thread has run.
    pub fn holder(&self) -> Holder {
        let s = self.mapping.shared();
        let generation = s.generation.load(Ordering::Acquire);
        if generation > 0 && self.died.load(Ordering::Acquire) == generation {
            Holder::Dead
        } else if s.holder_pid.load(Ordering::Acquire) != 0 {
            if self.mapping.owner_died() {
                Holder::Dead
            } else {
                Holder::Alive
            }
        } else {
            Holder::None
        }
    }

    /// Readable (an eventfd) once a holder has died; waits poll it next to the
    /// command event and drain it.
    pub fn event_fd(&self) -> i32 {
        self.event
    }
}

impl Drop for LifelineWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let others = self.mapping.shared().watchers.fetch_sub(1, Ordering::AcqRel) - 1;
        if others == 0 && self.holder() != Holder::Alive {
            self.mapping.unlink();
        }
        // SAFETY: our fd; the thread that wrote to it has ended.
        unsafe { libc::close(self.event) };
    }
}

/// The watching thread: waits for a holder, blocks on the mutex while it lives,
/// records its death.
fn watch(mapping: &Mapping, died: &AtomicU64, stop: &AtomicBool, event: i32) {
    let s = mapping.shared();
    while !stop.load(Ordering::Acquire) {
        let generation = s.generation.load(Ordering::Acquire);
        let pid = s.holder_pid.load(Ordering::Acquire);
        if pid == 0 || died.load(Ordering::Acquire) == generation {
            std::thread::sleep(IDLE_POLL);
            continue;
        }
        match mapping.lock_for(WATCH_SLICE) {
            libc::EOWNERDEAD => {
                // The holder died holding it (the lock is ours now): record the
                // death, say there is no holder, hand the lock back for the next.
                died.store(s.generation.load(Ordering::Acquire), Ordering::Release);
                s.holder_pid.store(0, Ordering::Release);
                mapping.recover();
                mapping.unlock();
                let one: u64 = 1;
                // SAFETY: writes 8 bytes from a live u64 to our eventfd.
                unsafe { libc::write(event, (&one as *const u64).cast(), 8) };
            }
            0 => {
                // The holder let go: it cleared its pid first (anything else is stale).
                s.holder_pid.store(0, Ordering::Release);
                mapping.unlock();
            }
            // ETIMEDOUT: the holder lives. Anything else: look again shortly.
            libc::ETIMEDOUT => {}
            _ => std::thread::sleep(IDLE_POLL),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn namespace(name: &str) -> Namespace {
        Namespace::new(&format!("lifeline-{name}-{}", std::process::id())).unwrap()
    }

    fn wait_until(what: &str, f: impl Fn() -> bool) {
        let start = Instant::now();
        while !f() {
            assert!(start.elapsed() < Duration::from_secs(2), "{what} never happened");
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    #[test]
    fn a_held_lifeline_reads_alive_and_a_released_one_none() {
        let ns = namespace("release");
        let watch = LifelineWatch::start(&ns).unwrap();
        assert_eq!(watch.holder(), Holder::None);
        let held = Lifeline::hold(&ns, Duration::from_secs(1)).unwrap();
        assert_eq!(watch.holder(), Holder::Alive);
        // A second controller of the namespace is refused while the first lives.
        let second = Lifeline::hold(&ns, Duration::from_millis(50));
        assert!(matches!(second, Err(IpcError::Occupied { pid, .. }) if pid == std::process::id()));
        drop(held);
        assert_eq!(watch.holder(), Holder::None);
        // The next controller takes it.
        let again = Lifeline::hold(&ns, Duration::from_secs(1)).unwrap();
        assert_eq!(watch.holder(), Holder::Alive);
        // Both gone, the namespace leaves no file behind.
        drop(again);
        drop(watch);
        let path = format!("/dev/shm/poise.{}.lifeline", ns.as_str());
        assert!(!std::path::Path::new(&path).exists(), "{path} left behind");
    }

    #[test]
    fn one_plant_per_namespace_beside_its_controller() {
        let ns = namespace("plant");
        let controller = Lifeline::hold(&ns, Duration::from_secs(1)).unwrap();
        // The plant's lifeline is its own: a controller does not occupy it.
        let plant = Lifeline::hold_as(&ns, Role::Plant, Duration::from_secs(1)).unwrap();
        let second = Lifeline::hold_as(&ns, Role::Plant, Duration::from_millis(50));
        match second {
            Err(e @ IpcError::Occupied { role: "plant", .. }) => {
                assert!(e.to_string().contains("already has a live plant"), "{e}")
            }
            other => panic!("a second plant: {:?}", other.map(|_| ())),
        }
        drop(plant);
        let next = Lifeline::hold_as(&ns, Role::Plant, Duration::from_secs(1)).unwrap();
        drop((next, controller));
        let path = format!("/dev/shm/poise.{}.plant-lifeline", ns.as_str());
        assert!(!std::path::Path::new(&path).exists(), "{path} left behind");
    }

    /// Run as a child process by the next test: holds the lifeline of the
    /// namespace in `POISE_LIFELINE_CHILD` until killed.
    #[test]
    fn lifeline_holder_child() {
        let Ok(name) = std::env::var("POISE_LIFELINE_CHILD") else {
            return;
        };
        let _held = Lifeline::hold(&Namespace::new(&name).unwrap(), Duration::from_secs(1)).unwrap();
        std::thread::sleep(Duration::from_secs(30));
    }

    /// A holder that dies holding the lock (a child process SIGKILLed) reads dead
    /// and wakes the event; the next holder reads alive.
    #[test]
    fn a_killed_holder_reads_dead_and_the_next_alive() {
        let ns = namespace("kill");
        let watch = LifelineWatch::start(&ns).unwrap();
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "lifeline::tests::lifeline_holder_child", "--nocapture"])
            .env("POISE_LIFELINE_CHILD", ns.as_str())
            .spawn()
            .unwrap();
        wait_until("the child holding the lifeline", || watch.holder() == Holder::Alive);
        child.kill().unwrap();
        wait_until("the death seen", || watch.holder() == Holder::Dead);
        child.wait().unwrap();
        // The watching thread writes the event (a little after the kernel's mark).
        let count = std::cell::Cell::new(0u64);
        wait_until("the event", || {
            let mut c = 0u64;
            // SAFETY: reads 8 bytes into a live u64 from the watch's non-blocking eventfd.
            let n = unsafe { libc::read(watch.event_fd(), (&mut c as *mut u64).cast(), 8) };
            count.set(c);
            n == 8
        });
        assert_eq!(count.get(), 1, "the event was written more than once");
        let _next = Lifeline::hold(&ns, Duration::from_secs(1)).unwrap();
        assert_eq!(watch.holder(), Holder::Alive);
    }

    /// A holder killed with no one watching: its mark stays in the mutex; a watch
    /// started then reads it dead, and the next holder (who inherits the lock from
    /// the dead one) reads alive, to that watch and a new one.
    #[test]
    fn a_death_nobody_watched_reads_dead_until_the_next_holder() {
        let ns = namespace("unwatched");
        let mapping = Mapping::open(&ns, Role::Controller).unwrap();
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "lifeline::tests::lifeline_holder_child", "--nocapture"])
            .env("POISE_LIFELINE_CHILD", ns.as_str())
            .spawn()
            .unwrap();
        wait_until("the child holding the lifeline", || {
            mapping.shared().holder_pid.load(Ordering::Acquire) != 0
        });
        assert!(!mapping.owner_died());
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(mapping.owner_died(), "the kernel did not mark the dead owner");
        let watch = LifelineWatch::start(&ns).unwrap();
        assert_eq!(watch.holder(), Holder::Dead);
        let _next = Lifeline::hold(&ns, Duration::from_secs(1)).unwrap();
        assert!(!mapping.owner_died(), "the next holder's lock still reads dead");
        assert_eq!(watch.holder(), Holder::Alive);
        assert_eq!(LifelineWatch::start(&ns).unwrap().holder(), Holder::Alive);
    }
}
