//! Byte pipes to a robot, real or simulated: link URLs, the [`Transport`] trait
//! a driver talks through, TCP and serial (tty) connections, and pseudo-terminals
//! ([`Pty`]) that a simulated robot serves a serial link on.
//!
//! URLs: `tcp://HOST[:PORT]` (the e-puck2's WiFi server; port 1000 by default),
//! `serial:///dev/rfcomm0` (Bluetooth rfcomm or USB serial), and, for a simulated
//! robot only, `pty` (a fresh pseudo-terminal).

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rustix::termios::{self, OptionalActions, SpecialCodeIndex};

/// Where a robot is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkUrl {
    /// `tcp://HOST[:PORT]`: WiFi (advanced sercom's sibling protocol, see
    /// `wallfollow_wire::wifi`).
    Tcp {
        /// Host name or address.
        host: String,
        /// Port (1000 unless given).
        port: u16,
    },
    /// `serial://PATH`: a tty speaking advanced sercom v2.
    Serial(PathBuf),
    /// `pty`: a new pseudo-terminal (a simulated robot's side only).
    Pty,
}

/// A link URL that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{url:?}: {why} (expected tcp://HOST[:PORT], serial:///PATH or pty)")]
pub struct UrlError {
    /// The text given.
    pub url: String,
    /// What is wrong.
    pub why: &'static str,
}

impl std::str::FromStr for LinkUrl {
    type Err = UrlError;
    fn from_str(s: &str) -> Result<Self, UrlError> {
        let err = |why| UrlError { url: s.to_owned(), why };
        if s == "pty" {
            return Ok(Self::Pty);
        }
        if let Some(rest) = s.strip_prefix("tcp://") {
            let rest = rest.trim_end_matches('/');
            let (host, port) = match rest.rsplit_once(':') {
                Some((h, p)) => (h, p.parse::<u16>().map_err(|_| err("the port is not a number 0..65535"))?),
                None => (rest, wallfollow_wire::wifi::PORT),
            };
            if host.is_empty() {
                return Err(err("no host"));
            }
            return Ok(Self::Tcp { host: host.to_owned(), port });
        }
        if let Some(path) = s.strip_prefix("serial://") {
            if !path.starts_with('/') {
                return Err(err("the serial path must be absolute"));
            }
            return Ok(Self::Serial(PathBuf::from(path)));
        }
        Err(err("unknown scheme"))
    }
}

impl fmt::Display for LinkUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Tcp { host, port } => write!(f, "tcp://{host}:{port}"),
            Self::Serial(p) => write!(f, "serial://{}", p.display()),
            Self::Pty => f.write_str("pty"),
        }
    }
}

/// A connected byte pipe to a robot.
pub trait Transport: Read + Write + Send {
    /// Makes reads give up after `timeout` (`None`: block). A read that times out
    /// returns `ErrorKind::WouldBlock` or `TimedOut` (TCP) or 0 bytes (serial).
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()>;
    /// Makes each write give up after `timeout` (`None`: block) when the other
    /// side does not take the bytes (a full tty buffer or socket window: a robot
    /// that stopped reading). A write that times out returns
    /// `ErrorKind::WouldBlock` or `TimedOut` and may have written part of its
    /// bytes.
    fn set_write_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()>;
    /// A second handle on the same pipe (for a reader thread).
    fn try_clone_box(&self) -> io::Result<Box<dyn Transport>>;
}

impl Transport for TcpStream {
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        TcpStream::set_read_timeout(self, timeout)
    }
    fn set_write_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        TcpStream::set_write_timeout(self, timeout)
    }
    fn try_clone_box(&self) -> io::Result<Box<dyn Transport>> {
        Ok(Box::new(self.try_clone()?))
    }
}

/// A tty in raw mode (no echo, no line editing, no CR/LF translation).
///
/// Reads go through a blocking descriptor (with the tty's own timeout, VTIME);
/// writes through a second, non-blocking one on the same tty, so that a write to
/// a robot that stopped reading (its tty buffer full) can give up at a deadline
/// instead of blocking the writer for ever ([`Transport::set_write_timeout`]).
#[derive(Debug)]
pub struct Serial {
    file: File,
    writer: File,
    write_timeout: Option<Duration>,
}

impl Serial {
    /// Opens `path` read-write and puts it in raw mode at 115200 baud (ignored by
    /// rfcomm and pseudo-terminals). Writes block until a write timeout is set.
    pub fn open(path: &Path) -> io::Result<Self> {
        use std::os::unix::fs::OpenOptionsExt;
        let file = OpenOptions::new().read(true).write(true).open(path)?;
        make_raw(&file, Some(115_200))?;
        let flags = rustix::fs::OFlags::NONBLOCK | rustix::fs::OFlags::NOCTTY;
        let writer = OpenOptions::new().write(true).custom_flags(flags.bits() as i32).open(path)?;
        Ok(Self { file, writer, write_timeout: None })
    }
}

/// Raw mode on a tty; blocking reads of at least one byte.
pub fn make_raw(fd: impl AsFd, speed: Option<u32>) -> io::Result<()> {
    let mut t = termios::tcgetattr(&fd)?;
    t.make_raw();
    if let Some(s) = speed {
        // a pseudo-terminal may refuse a speed: raw mode is what matters
        let _ = t.set_speed(s);
    }
    t.special_codes[SpecialCodeIndex::VMIN] = 1;
    t.special_codes[SpecialCodeIndex::VTIME] = 0;
    termios::tcsetattr(&fd, OptionalActions::Now, &t)?;
    Ok(())
}

impl Read for Serial {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.file.read(buf)
    }
}

impl Write for Serial {
    /// Writes what the tty takes now; when it takes nothing (its buffer is full),
    /// waits for room, at most the write timeout (then `ErrorKind::TimedOut`).
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        use rustix::event::{PollFd, PollFlags, Timespec, poll};
        let deadline = self.write_timeout.map(|t| std::time::Instant::now() + t);
        loop {
            match (&self.writer).write(buf) {
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    let left = match deadline {
                        None => None,
                        Some(d) => {
                            let left = d.saturating_duration_since(std::time::Instant::now());
                            if left.is_zero() {
                                return Err(io::Error::new(
                                    io::ErrorKind::TimedOut,
                                    "the tty took no bytes in time (is the robot still reading?)",
                                ));
                            }
                            Some(left)
                        }
                    };
                    let ts =
                        left.map(|d| Timespec { tv_sec: d.as_secs() as _, tv_nsec: d.subsec_nanos().into() });
                    let mut fds = [PollFd::new(&self.writer, PollFlags::OUT)];
                    match poll(&mut fds, ts.as_ref()) {
                        Ok(_) | Err(rustix::io::Errno::INTR) => {}
                        Err(e) => return Err(e.into()),
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                r => return r,
            }
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

impl Transport for Serial {
    /// With a timeout, VMIN = 0 and VTIME = the timeout in tenths of a second
    /// (rounded up, at most 25.5 s): a read returns what arrived, or 0 bytes.
    fn set_read_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        let mut t = termios::tcgetattr(&self.file)?;
        match timeout {
            None => {
                t.special_codes[SpecialCodeIndex::VMIN] = 1;
                t.special_codes[SpecialCodeIndex::VTIME] = 0;
            }
            Some(d) => {
                let tenths = d.as_millis().div_ceil(100).clamp(1, 255) as u8;
                t.special_codes[SpecialCodeIndex::VMIN] = 0;
                t.special_codes[SpecialCodeIndex::VTIME] = tenths;
            }
        }
        termios::tcsetattr(&self.file, OptionalActions::Now, &t)?;
        Ok(())
    }
    fn set_write_timeout(&mut self, timeout: Option<Duration>) -> io::Result<()> {
        self.write_timeout = timeout;
        Ok(())
    }
    fn try_clone_box(&self) -> io::Result<Box<dyn Transport>> {
        Ok(Box::new(Serial {
            file: self.file.try_clone()?,
            writer: self.writer.try_clone()?,
            write_timeout: self.write_timeout,
        }))
    }
}

/// Connects to a robot (`pty` is not something to connect to).
pub fn connect(url: &LinkUrl) -> io::Result<Box<dyn Transport>> {
    match url {
        LinkUrl::Tcp { host, port } => {
            let s = TcpStream::connect((host.as_str(), *port))?;
            s.set_nodelay(true)?;
            Ok(Box::new(s))
        }
        LinkUrl::Serial(path) => Ok(Box::new(Serial::open(path)?)),
        LinkUrl::Pty => Err(io::Error::new(io::ErrorKind::InvalidInput, "a pty is served, not connected to")),
    }
}

/// A pseudo-terminal: the master side a simulated robot reads and writes, and the
/// slave's path a client opens as its serial port. The slave is kept open too,
/// in raw mode, so that a client closing it does not end the master's reads and a
/// client may reopen it.
#[derive(Debug)]
pub struct Pty {
    /// The master side.
    pub master: File,
    /// The slave's path, `/dev/pts/N`.
    pub path: PathBuf,
    /// The slave, held open.
    _slave: File,
}

impl Pty {
    /// A new pseudo-terminal in raw mode.
    pub fn open() -> io::Result<Self> {
        use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};
        let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY)?;
        grantpt(&master)?;
        unlockpt(&master)?;
        let name = ptsname(&master, Vec::new())?;
        let path = PathBuf::from(name.to_string_lossy().into_owned());
        let slave = OpenOptions::new().read(true).write(true).open(&path)?;
        make_raw(&slave, None)?;
        Ok(Self { master: File::from(master), path, _slave: slave })
    }

    /// The URL a driver connects to: `serial:///dev/pts/N`.
    pub fn url(&self) -> LinkUrl {
        LinkUrl::Serial(self.path.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_parse_and_print() {
        let t: LinkUrl = "tcp://127.0.0.1:1000".parse().unwrap();
        assert_eq!(t, LinkUrl::Tcp { host: "127.0.0.1".into(), port: 1000 });
        assert_eq!("tcp://epuck".parse::<LinkUrl>().unwrap().to_string(), "tcp://epuck:1000");
        assert_eq!("serial:///dev/rfcomm0".parse::<LinkUrl>().unwrap().to_string(), "serial:///dev/rfcomm0");
        assert_eq!("pty".parse::<LinkUrl>().unwrap(), LinkUrl::Pty);
        for bad in ["udp://x", "tcp://:5", "tcp://h:99999", "serial://dev/x", ""] {
            assert!(bad.parse::<LinkUrl>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_write_to_a_tty_nobody_reads_gives_up_at_its_timeout() {
        // the pty's master is never read: its buffer fills, then writes wait
        let p = Pty::open().unwrap();
        let mut client = Serial::open(&p.path).unwrap();
        client.set_write_timeout(Some(Duration::from_millis(50))).unwrap();
        let chunk = [0u8; 1024];
        let mut total = 0usize;
        let err = loop {
            match client.write(&chunk) {
                Ok(n) => total += n,
                Err(e) => break e,
            }
            assert!(total < 1 << 24, "the tty took {total} bytes");
        };
        assert_eq!(err.kind(), io::ErrorKind::TimedOut, "{err}");
        assert!(total > 0);
        let t = std::time::Instant::now();
        let err = client.write_all(&chunk).unwrap_err();
        let took = t.elapsed();
        assert_eq!(err.kind(), io::ErrorKind::TimedOut, "{err}");
        assert!(took >= Duration::from_millis(45) && took < Duration::from_millis(1000), "{took:?}");
        // once the robot reads again, writes go through
        let mut sink = vec![0u8; 1 << 16];
        let _ = p.master.try_clone().unwrap().read(&mut sink).unwrap();
        assert!(client.write(&[0u8]).is_ok());
    }

    #[test]
    fn pty_passes_bytes_both_ways_unchanged() {
        let mut p = Pty::open().unwrap();
        let mut client = Serial::open(&p.path).unwrap();
        // bytes a line discipline would mangle: CR, LF, ^C, ^D, 0x00, 0xFF
        let bytes = [b'\r', b'\n', 3, 4, 0, 0xFF, 0x11, 0x13];
        client.write_all(&bytes).unwrap();
        let mut got = [0u8; 8];
        p.master.read_exact(&mut got).unwrap();
        assert_eq!(got, bytes);
        p.master.write_all(&bytes).unwrap();
        client.read_exact(&mut got).unwrap();
        assert_eq!(got, bytes);
    }
}
