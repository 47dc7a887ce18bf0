//! Serving the emulator on a pseudo-terminal.

use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use super::Emulator;
use crate::{Error, Result, SerialConfig, SerialTransport, Transport};

/// How long a [`PtyTransport`] waits at most for the emulator to take up a request or for its
/// reply to come through the pseudo-terminal before it gives up (a hang guard, not a timing
/// model: on a loaded machine the emulator's thread may wait far longer than a reply's time on
/// the wire before it is scheduled, and that wait is not the bus's). A wait past it is a timeout
/// and nothing else: the transport's counts stay the emulator's, so the request the emulator had
/// not yet taken up, and its late reply, are waited for (and the reply dropped) before the next
/// request is sent.
pub const PTY_STALL_LIMIT: Duration = Duration::from_secs(2);

/// What the serving thread has done, in bytes since it started: the twin of a wire's state.
#[derive(Debug, Default, Clone, Copy)]
struct Progress {
    /// Instruction bytes read from the master side and processed.
    consumed: u64,
    /// Reply bytes written to the master side.
    written: u64,
    /// How long after taking up the request the emulator waits before it writes the reply it is
    /// now waiting to write (a return delay, an injected delay); `None` when no write is pending.
    pending_delay: Option<Duration>,
}

type SharedProgress = Arc<Mutex<Progress>>;

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The emulator served on the master side of a pseudo-terminal, in a background thread.
///
/// Clients open [`path`](Self::path) (the slave side, e.g. `/dev/pts/5`) as a serial port. The
/// servos' clock follows real time; return delays and injected delays are slept before a reply
/// is written (one write per reply). The baud rate a client sets on the pseudo-terminal has no
/// effect on its speed.
///
/// The emulator stays reachable while it serves: [`with`](Self::with) locks it between
/// transactions, from any thread (`PtyEmulator` is `Sync`; share it by reference or in an
/// `Arc`), so a digital twin can read each servo's shaft ([`VirtualServo::position`]) and set
/// its load ([`VirtualServo::set_load`]) while a client drives the bus.
/// [`vanish`](Self::vanish) (or [`stop`](Self::stop), or drop) closes the master side: the
/// client's next read or write fails as an unplugged adapter's does.
///
/// [`VirtualServo::position`]: super::VirtualServo::position
/// [`VirtualServo::set_load`]: super::VirtualServo::set_load
#[derive(Debug)]
pub struct PtyEmulator {
    path: String,
    stop: Arc<AtomicBool>,
    shared: Arc<Mutex<Emulator>>,
    progress: SharedProgress,
    handle: Option<JoinHandle<()>>,
}

impl PtyEmulator {
    /// Opens a pseudo-terminal and starts serving `emulator` on it.
    ///
    /// # Errors
    /// [`Error::Device`] when no pseudo-terminal can be opened or its serving thread cannot be
    /// started.
    pub fn spawn(emulator: Emulator) -> Result<Self> {
        let (mut master, slave) =
            TTYPort::pair().map_err(|e| Error::device("a new pseudo-terminal", e))?;
        let path = slave.name().ok_or_else(|| {
            Error::device(
                "a new pseudo-terminal",
                std::io::Error::new(std::io::ErrorKind::NotFound, "it has no slave name"),
            )
        })?;
        master
            .set_timeout(Duration::from_millis(2))
            .map_err(|e| Error::device(path.as_str(), e))?;
        let stop = Arc::new(AtomicBool::new(false));
        let shared = Arc::new(Mutex::new(emulator));
        let progress = SharedProgress::default();
        let (stop2, shared2, progress2) = (
            Arc::clone(&stop),
            Arc::clone(&shared),
            Arc::clone(&progress),
        );
        let handle = std::thread::Builder::new()
            .name("dxl-emulator".into())
            .spawn(move || serve(&mut master, slave, &stop2, &shared2, &progress2))
            .map_err(|e| Error::device(path.as_str(), e))?;
        Ok(Self {
            path,
            stop,
            shared,
            progress,
            handle: Some(handle),
        })
    }

    /// Opens the pseudo-terminal as a [`PtyTransport`]: a [`SerialTransport`] on
    /// [`path`](Self::path) whose reply deadlines count only the time the emulator has had the
    /// request, so a loaded machine cannot turn a reply into a timeout. See [`PtyTransport`].
    ///
    /// # Errors
    /// Those of [`SerialTransport::open`]; [`Error::InvalidConfig`] with echo suppression on.
    pub fn transport(&self, config: SerialConfig) -> Result<PtyTransport> {
        if config.echoes() {
            return Err(Error::InvalidConfig {
                name: "echo suppression",
                value: "on".into(),
                reason: "a pseudo-terminal has no half-duplex echo; use SerialTransport to test it",
            });
        }
        let inner = SerialTransport::open(&self.path, config)?;
        // Start in step with the emulator: whatever an earlier client left on the line is that
        // client's.
        let start = *lock(&self.progress);
        Ok(PtyTransport {
            inner,
            progress: Arc::clone(&self.progress),
            sent: start.consumed,
            received: start.written,
            sent_at: Instant::now(),
            stalls: 0,
        })
    }

    /// The device path clients open.
    #[must_use]
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Runs `f` on the emulator (between transactions).
    pub fn with<R>(&self, f: impl FnOnce(&mut Emulator) -> R) -> R {
        let mut guard = self
            .shared
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f(&mut guard)
    }

    /// Whether the serving thread is still running.
    #[must_use]
    pub fn is_running(&self) -> bool {
        self.handle.as_ref().is_some_and(|h| !h.is_finished())
    }

    /// Stops serving and closes the pseudo-terminal's master side, as an adapter pulled out
    /// mid-run: returns once the serving thread has ended (within a few milliseconds), after
    /// which clients' reads and writes on the slave fail. The emulator's state stays available
    /// through [`with`](Self::with).
    pub fn vanish(&self) {
        self.stop.store(true, Ordering::Relaxed);
        // The serving thread checks the flag at least every 2 ms (its read timeout), plus the
        // reply delay it may be sleeping (at most 5 s, only with injected delays).
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.is_running() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Stops serving (closing the master side) and returns the emulator's final state.
    #[must_use]
    pub fn stop(mut self) -> Emulator {
        self.halt();
        self.with(|e| e.clone())
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for PtyEmulator {
    fn drop(&mut self) {
        self.halt();
    }
}

fn serve(
    master: &mut TTYPort,
    slave: TTYPort,
    stop: &AtomicBool,
    shared: &Mutex<Emulator>,
    progress: &Mutex<Progress>,
) {
    // Keep the slave open so the master does not see a hang-up between clients.
    let _slave = slave;
    let mut buf = [0u8; 4096];
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(e)
                if e.kind() == std::io::ErrorKind::TimedOut
                    || e.kind() == std::io::ErrorKind::WouldBlock =>
            {
                0
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => 0,
            Err(_) => {
                // EIO while no client has the slave open: wait and retry.
                std::thread::sleep(Duration::from_millis(5));
                0
            }
        };
        let now = Instant::now();
        let responses = {
            let mut emu = shared
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            emu.advance((now - last).as_secs_f64());
            if n > 0 {
                emu.process(&buf[..n])
            } else {
                Vec::new()
            }
        };
        last = now;
        // The bytes are counted as consumed only once every reply they caused is written, or
        // once a delayed reply's due time is published: a client waiting for the emulator then
        // never mistakes "not yet written" for "no reply".
        let mut written = 0u64;
        let mut published = n == 0;
        for r in responses {
            if r.bytes.is_empty() {
                continue;
            }
            if r.delay_s > 0.0 {
                let delay = Duration::from_secs_f64(r.delay_s.min(5.0));
                {
                    let mut p = lock(progress);
                    if !published {
                        p.consumed += n as u64;
                        published = true;
                    }
                    p.written += written;
                    p.pending_delay = Some(delay);
                }
                written = 0;
                std::thread::sleep(delay);
            }
            let _ = master.write_all(&r.bytes);
            let _ = master.flush();
            written += r.bytes.len() as u64;
        }
        if !published || written > 0 {
            let mut p = lock(progress);
            if !published {
                p.consumed += n as u64;
            }
            p.written += written;
            p.pending_delay = None;
        } else if n > 0 {
            lock(progress).pending_delay = None;
        }
    }
}

/// A [`SerialTransport`] on a [`PtyEmulator`]'s pseudo-terminal whose reply deadlines are the
/// emulator's, not the scheduler's: what a digital twin's bus needs on a shared machine.
///
/// A real adapter answers in the reply's time on the wire plus its latency; an emulator in
/// another thread answers when the operating system next runs that thread, which on a loaded
/// machine can be tens of milliseconds later. A `PtyTransport` knows how far the emulator has
/// got (the instruction bytes it has taken up, the reply bytes it has written, a reply it has
/// decided to delay), and counts a reply missing only when the bus's deadline has passed **and**
/// the emulator has taken up everything sent, written every reply it will write by then, and
/// every written byte has been read. So an injected drop, a corrupt reply or a delay beyond the
/// deadline behave exactly as on a real bus (detected at the deadline computed from the
/// [`SerialConfig`]), while a thread descheduled for a while only makes the transaction take
/// longer. [`PTY_STALL_LIMIT`] bounds every wait, so a hung emulator is a timeout, not a hang.
///
/// # Example
/// ```
/// use std::time::Duration;
/// use model_o::{Bus, SerialConfig, emulator::{Emulator, PtyEmulator}};
/// let pty = PtyEmulator::spawn(Emulator::new(&[1]))?;
/// let config = SerialConfig::new(1_000_000).latency(Duration::from_millis(1));
/// let mut bus = Bus::new(pty.transport(config)?);
/// assert_eq!(bus.ping(1)?.id, 1);
/// assert!(bus.ping(2).is_err()); // no servo 2: a timeout at the deadline, as on a real bus
/// # Ok::<(), model_o::Error>(())
/// ```
#[derive(Debug)]
pub struct PtyTransport {
    inner: SerialTransport,
    progress: SharedProgress,
    /// Instruction bytes written by this transport (on the emulator's count).
    sent: u64,
    /// Reply bytes read by this transport (on the emulator's count).
    received: u64,
    /// When the last packet was sent.
    sent_at: Instant,
    stalls: u64,
}

impl PtyTransport {
    /// How many waits ran into [`PTY_STALL_LIMIT`] (the emulator did not keep up); each was then
    /// treated as a timeout. The counts of bytes sent and received stay exact through a stall:
    /// taking them afresh from the emulator's, while a request was still in the pseudo-terminal
    /// on its way to it, would count that request as taken up before it was and every later one
    /// as soon as it was sent, and a reply the emulator's thread was merely slow to write would
    /// then be a timeout at the deadline.
    #[must_use]
    pub fn stalls(&self) -> u64 {
        self.stalls
    }

    /// The serial transport underneath.
    #[must_use]
    pub fn serial(&self) -> &SerialTransport {
        &self.inner
    }

    /// Whether the emulator has taken up everything sent and every reply byte it has written has
    /// been read; with `window` (the time the bus allows a reply, from the send), also that no
    /// reply is still to come within it: a reply the emulator delays longer than the window
    /// (counted from when it took the request up, the emulator's time) is late, as on a wire.
    fn settled(&self, window: Option<Duration>) -> bool {
        let p = *lock(&self.progress);
        p.consumed >= self.sent
            && self.received >= p.written
            && match (p.pending_delay, window) {
                (None, _) => true,
                (Some(delay), Some(window)) => delay > window,
                (Some(_), None) => false,
            }
    }
}

/// How long one read waits before the emulator's progress is looked at again.
const POLL: Duration = Duration::from_millis(1);

impl Transport for PtyTransport {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        // Discard pending input by reading it, so that every reply byte is counted: first wait
        // until the emulator is done with the previous transaction (late replies included).
        let limit = Instant::now() + PTY_STALL_LIMIT;
        let mut scratch = [0u8; 256];
        let mut settled = true;
        while !self.settled(None) {
            if Instant::now() >= limit {
                self.stalls += 1;
                settled = false;
                break;
            }
            let n = self.inner.read_until(&mut scratch, Instant::now() + POLL)?;
            self.received += n as u64;
        }
        if settled {
            // Nothing is owed to this client: whatever is pending is an earlier client's.
            self.inner.send(packet)?;
        } else {
            // Replies still owed to it are read and counted later (the bus drops late ones as
            // on a real bus), not flushed unseen: the counts stay the emulator's.
            self.inner.write_packet(packet)?;
        }
        self.sent += packet.len() as u64;
        self.sent_at = Instant::now();
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        let limit = Instant::now().max(deadline) + PTY_STALL_LIMIT;
        loop {
            let now = Instant::now();
            // Bytes already there are returned at once; otherwise wait a little for them (up to
            // the deadline, then a poll at a time while the emulator is still at work).
            let until = if now < deadline {
                deadline.min(now + POLL)
            } else {
                now + POLL
            };
            let n = self.inner.read_until(buf, until)?;
            if n > 0 {
                self.received += n as u64;
                return Ok(n);
            }
            let now = Instant::now();
            let window = deadline.saturating_duration_since(self.sent_at);
            if now >= deadline && self.settled(Some(window)) {
                return Ok(0);
            }
            if now >= limit {
                self.stalls += 1;
                return Ok(0);
            }
        }
    }

    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        self.inner.reply_timeout(reply_bytes)
    }
}
