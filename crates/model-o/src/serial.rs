//! The serial-port [`Transport`]: a USB adapter (U2D2, FTDI, CH340), an on-board UART, or a
//! pseudo-terminal.

use std::io::{Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use serialport::{ClearBuffer, SerialPort, TTYPort};

use crate::transport::{Transport, byte_time};
use crate::{Error, Result};

/// How a [`SerialTransport`] opens and times its port.
///
/// # Example
/// ```
/// use std::time::Duration;
/// use model_o::SerialConfig;
/// let config = SerialConfig::new(4_000_000)
///     .latency(Duration::from_millis(1))
///     .return_delay(Duration::ZERO)
///     .echo(false);
/// assert_eq!(config.baud_rate(), 4_000_000);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use]
pub struct SerialConfig {
    baud: u32,
    latency: Duration,
    return_delay: Duration,
    margin: Duration,
    echo: bool,
    low_latency: bool,
}

impl SerialConfig {
    /// Defaults for `baud`: 16 ms adapter latency (an FTDI chip's default latency timer), the
    /// factory return delay (500 µs), a 2 ms margin, no echo suppression, and an attempt to set
    /// the adapter's latency timer to 1 ms (which, when it succeeds, sets the latency to 1 ms).
    pub fn new(baud: u32) -> Self {
        Self {
            baud,
            latency: Duration::from_millis(16),
            return_delay: Duration::from_micros(500),
            margin: Duration::from_millis(2),
            echo: false,
            low_latency: true,
        }
    }

    /// The baud rate.
    #[must_use]
    pub fn baud_rate(&self) -> u32 {
        self.baud
    }

    /// The adapter's latency (USB latency timer, or its equivalent), counted twice per reply.
    pub fn latency(mut self, latency: Duration) -> Self {
        self.latency = latency;
        self
    }

    /// The servos' Return Delay Time.
    pub fn return_delay(mut self, delay: Duration) -> Self {
        self.return_delay = delay;
        self
    }

    /// Extra time allowed for each reply beyond the computed one.
    pub fn margin(mut self, margin: Duration) -> Self {
        self.margin = margin;
        self
    }

    /// Whether the adapter echoes what it sends (half-duplex adapters without a direction
    /// line): the echo is then read back and discarded after every send.
    pub fn echo(mut self, echo: bool) -> Self {
        self.echo = echo;
        self
    }

    /// Whether echo suppression is on.
    #[cfg(feature = "emulator")]
    pub(crate) fn echoes(&self) -> bool {
        self.echo
    }

    /// Whether to try setting the USB latency timer to 1 ms on open (Linux `ttyUSB*` only).
    pub fn low_latency(mut self, on: bool) -> Self {
        self.low_latency = on;
        self
    }
}

/// A serial port as a [`Transport`].
///
/// `send` flushes pending input, then writes the packet in one `write` call; `receive` waits in
/// the kernel (`poll`) until bytes arrive or the deadline passes — no busy waiting. Timeouts come
/// from the baud rate and the reply length ([`Transport::reply_timeout`]).
///
/// Opening a pseudo-terminal works with `serialport` 4.10 (checked by this crate's tests, which
/// open the slave side of a pty made by `emulator::PtyEmulator`, feature `emulator`): the baud
/// rate is set with the termios ioctls a pty accepts, and exclusive access is taken with
/// `TIOCEXCL`, which a pty also supports.
#[derive(Debug)]
pub struct SerialTransport {
    port: TTYPort,
    path: String,
    config: SerialConfig,
    echo_buf: Vec<u8>,
    low_latency_set: bool,
}

impl SerialTransport {
    /// Opens `path` (8N1, no flow control).
    ///
    /// # Errors
    /// [`Error::Device`] when the port cannot be opened or configured;
    /// [`Error::InvalidConfig`] for a zero baud rate.
    pub fn open(path: &str, config: SerialConfig) -> Result<Self> {
        if config.baud == 0 {
            return Err(Error::InvalidConfig {
                name: "baud rate",
                value: "0".into(),
                reason: "must be positive",
            });
        }
        let mut config = config;
        let low_latency_set = config.low_latency && set_usb_low_latency(path);
        if low_latency_set {
            config.latency = config.latency.min(Duration::from_millis(1));
        }
        let port = serialport::new(path, config.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(1))
            .open_native()
            .map_err(|e| Error::device(path, e))?;
        Ok(Self {
            port,
            path: path.to_owned(),
            config,
            echo_buf: Vec::new(),
            low_latency_set,
        })
    }

    /// The configuration in force (latency lowered to 1 ms when the latency timer was set).
    pub fn config(&self) -> SerialConfig {
        self.config
    }

    /// Whether the USB latency timer was set to 1 ms on open.
    #[must_use]
    pub fn low_latency_set(&self) -> bool {
        self.low_latency_set
    }

    /// A device error ([`Error::Device`]), or [`Error::PortGone`] when the port has gone away
    /// (a USB adapter unplugged, a pseudo-terminal whose master closed): poll reports a hang-up,
    /// a read or write fails with EIO/ENXIO/ENODEV or a broken pipe. `e` is an `io::Error` or a
    /// `serialport::Error` (which keeps the kind and message only: then a hang-up is a broken
    /// pipe, or kind `Other` saying "I/O error").
    fn device_error(&self, e: impl Into<std::io::Error>) -> Error {
        let e: std::io::Error = e.into();
        let gone = matches!(e.raw_os_error(), Some(5 | 6 | 19))
            || e.kind() == std::io::ErrorKind::BrokenPipe
            || (e.kind() == std::io::ErrorKind::Other && e.to_string().contains("I/O error"));
        let (device, source) = (self.path.clone(), e.into());
        if gone {
            Error::PortGone { device, source }
        } else {
            Error::Device { device, source }
        }
    }

    pub(crate) fn read_until(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        let now = Instant::now();
        if now >= deadline {
            return Ok(0);
        }
        self.port
            .set_timeout(deadline - now)
            .map_err(|e| self.device_error(e))?;
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(0)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(self.device_error(e)),
        }
    }

    /// Writes `packet` whole and drains it to the line, without discarding pending input first
    /// (what [`Transport::send`] does): for a client that counts every byte it reads
    /// (`emulator::PtyTransport`), whose pending input may still be owed to it.
    pub(crate) fn write_packet(&mut self, packet: &[u8]) -> Result<()> {
        let mut written = self.port.write(packet).map_err(|e| self.device_error(e))?;
        // A tty accepts a whole small packet at once; finish a partial write all the same.
        while written < packet.len() {
            written += self
                .port
                .write(&packet[written..])
                .map_err(|e| self.device_error(e))?;
        }
        self.port.flush().map_err(|e| self.device_error(e))
    }
}

impl Transport for SerialTransport {
    fn send(&mut self, packet: &[u8]) -> Result<()> {
        self.port
            .clear(ClearBuffer::Input)
            .map_err(|e| self.device_error(e))?;
        self.write_packet(packet)?;
        if self.config.echo {
            let deadline = Instant::now() + self.reply_timeout(packet.len());
            let mut echo = std::mem::take(&mut self.echo_buf);
            echo.resize(packet.len(), 0);
            let mut got = 0;
            while got < packet.len() {
                let n = self.read_until(&mut echo[got..], deadline)?;
                if n == 0 {
                    break;
                }
                got += n;
            }
            self.echo_buf = echo;
        }
        Ok(())
    }

    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize> {
        self.read_until(buf, deadline)
    }

    fn reply_timeout(&self, reply_bytes: usize) -> Duration {
        byte_time(reply_bytes, self.config.baud)
            + self.config.return_delay
            + self.config.latency * 2
            + self.config.margin
    }
}

/// Tries to set the latency timer of a Linux USB-serial adapter (`/dev/ttyUSB*`, or a symlink to
/// one) to 1 ms through sysfs. Returns whether it was set; never fails (a pty, an ACM device or a
/// missing permission simply return `false`).
#[must_use]
pub fn set_usb_low_latency(path: &str) -> bool {
    let Ok(real) = std::fs::canonicalize(Path::new(path)) else {
        return false;
    };
    let Some(name) = real.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    if !name.starts_with("ttyUSB") {
        return false;
    }
    let sysfs = format!("/sys/bus/usb-serial/devices/{name}/latency_timer");
    std::fs::write(&sysfs, b"1").is_ok()
}
