//! Sharing a copy ([`serve`]) and joining one ([`join`]): the loop each connection runs on
//! both sides, and reconnection.

use std::collections::BTreeMap;
#[cfg(not(target_arch = "wasm32"))]
use std::net::TcpListener;
#[cfg(not(target_arch = "wasm32"))]
use std::sync::Arc;
#[cfg(not(target_arch = "wasm32"))]
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use web_time::Instant;

use geosketch_core::merge::Versions;

use super::copy::SharedCopy;
#[cfg(not(target_arch = "wasm32"))]
use super::link::Link;
use super::link::LinkError;
use super::protocol::{Message, Preview};

/// Send a [`Message::Ping`] when nothing was sent for this long.
const HEARTBEAT: Duration = Duration::from_secs(2);

/// Give a connection up when nothing came for this long.
const SILENCE: Duration = Duration::from_secs(10);

/// The longest wait between tries to reconnect.
pub(crate) const MOST_BACKOFF: Duration = Duration::from_secs(5);

/// How a connection's loop ends.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Until {
    /// When the other side leaves, the network drops or `stop` is set.
    Stopped,
    /// Once both sides have each other's edits, acknowledged (`sync join --once`).
    Exchanged,
}

/// A generation no copy reaches: edits of the current one are still to go.
const PHOTOS_PENDING: u64 = u64::MAX - 1;

/// One side of a connection's exchange, apart from the transport it goes over: the desktop
/// runs it on a thread over a [`Link`] ([`run`]), a page runs it on the page's thread over the
/// browser's WebSocket. It takes in the messages that arrive ([`Conversation::take`]) and says
/// what to send ([`Conversation::step`]): the edits the other side lacks, the devices, what
/// each device draws, and a [`Message::Ping`] when nothing else went for a while.
pub struct Conversation {
    is_host: bool,
    conn: u64,
    until: Until,
    /// The other device's name.
    peer_name: String,
    /// What the other side has seen, once it said.
    peer: Option<Versions>,
    /// The copy's generation last sent, and the devices'.
    sent_generation: u64,
    sent_devices: u64,
    /// The last edits sent, and the last the other side acknowledged.
    seq: u64,
    acked: u64,
    got_edits: bool,
    /// The drawings last sent, and the generation they were taken at.
    sent_drawings: BTreeMap<String, Preview>,
    drawings_generation: u64,
    /// How long this side has listened and heard nothing (see [`Conversation::step`]), and
    /// how long it waits so before it gives the connection up.
    quiet: Duration,
    silence: Duration,
    last_step: Instant,
    last_out: Instant,
}

impl Conversation {
    /// Starts the exchange with the device named `peer` over connection `conn`; `out` gets the
    /// first message, this copy's versions.
    pub fn new(
        copy: &SharedCopy,
        is_host: bool,
        conn: u64,
        until: Until,
        peer: &str,
        out: &mut Vec<Message>,
    ) -> Conversation {
        let (versions, _) = copy.versions();
        out.push(Message::Versions(versions));
        Conversation {
            is_host,
            conn,
            until,
            peer_name: peer.to_string(),
            peer: None,
            sent_generation: u64::MAX,
            sent_devices: 0,
            seq: 0,
            acked: 0,
            got_edits: false,
            sent_drawings: BTreeMap::new(),
            drawings_generation: 0,
            quiet: Duration::ZERO,
            silence: SILENCE,
            last_step: Instant::now(),
            last_out: Instant::now(),
        }
    }

    /// Waits `silence` (not `SILENCE`) for the other side before it gives the connection
    /// up: a page, whose browser may hold a socket's messages back for seconds while it
    /// handles a stroke's input and frames.
    pub fn with_silence(mut self, silence: Duration) -> Conversation {
        self.silence = silence;
        self
    }

    /// Takes in a message from the other side; `out` gets the answer, if one is due.
    pub fn take(
        &mut self,
        copy: &SharedCopy,
        message: Message,
        out: &mut Vec<Message>,
    ) -> Result<(), LinkError> {
        self.quiet = Duration::ZERO;
        match message {
            Message::Versions(v) => self.peer = Some(v),
            Message::Edits {
                seq: theirs,
                upto,
                delta,
            } => {
                let changed = copy
                    .take_in(&delta)
                    .map_err(|e| LinkError::Broken(format!("{e:#}")))?;
                self.send(out, Message::Ack(theirs));
                if changed {
                    (copy.say)(&format!("merged edits from {}", self.peer_name));
                }
                if let Some(p) = &mut self.peer {
                    p.join(&upto);
                }
                self.got_edits = true;
            }
            Message::Ack(n) => self.acked = self.acked.max(n),
            Message::Ping => {}
            Message::Devices(d) => {
                if !self.is_host {
                    copy.lock().set_devices(d);
                    (copy.notify)();
                }
            }
            Message::Drawing { device, preview } => {
                if copy.lock().set_drawing(&device, preview, Some(self.conn)) {
                    (copy.notify)();
                }
            }
            Message::Bye => return Err(LinkError::Closed(String::new())),
        }
        Ok(())
    }

    fn send(&mut self, out: &mut Vec<Message>, message: Message) {
        out.push(message);
        self.last_out = Instant::now();
    }

    /// What is due now goes into `out`. Returns whether the exchange is over (with
    /// [`Until::Exchanged`], once both sides have each other's edits, acknowledged), and
    /// fails when the other side has been silent too long.
    pub fn step(&mut self, copy: &SharedCopy, out: &mut Vec<Message>) -> Result<bool, LinkError> {
        // Edits the other side lacks; the first answer to its versions goes even when empty,
        // so that it knows the exchange is done.
        if let Some(mut p) = self.peer.take() {
            let generation = copy.lock().generation;
            if generation != self.sent_generation {
                let (delta, upto) = copy.delta_since(&p);
                if upto.is_ahead_of(&p) || self.sent_generation == u64::MAX {
                    self.seq += 1;
                    let seq = self.seq;
                    self.send(
                        out,
                        Message::Edits {
                            seq,
                            upto: upto.clone(),
                            delta,
                        },
                    );
                    p.join(&upto);
                }
                // Photos past one message's share go in the next: until then this
                // generation is not done.
                let (all, _) = copy.versions();
                self.sent_generation = if all.is_ahead_of(&p) {
                    PHOTOS_PENDING
                } else {
                    generation
                };
            }
            self.peer = Some(p);
        }
        if self.is_host {
            let (generation, devices) = {
                let s = copy.lock();
                (s.devices_generation, s.devices.clone())
            };
            if generation != self.sent_devices {
                self.send(out, Message::Devices(devices));
                self.sent_devices = generation;
            }
        }
        // What the devices draw, to the others (never back to where it came from).
        let drawings = {
            let s = copy.lock();
            (s.drawings_generation != self.drawings_generation).then(|| {
                self.drawings_generation = s.drawings_generation;
                s.drawings
                    .iter()
                    .filter(|(_, (_, from))| *from != Some(self.conn))
                    .map(|(d, (p, _))| (d.clone(), p.clone()))
                    .collect::<BTreeMap<_, _>>()
            })
        };
        if let Some(now) = drawings {
            for (device, preview) in &now {
                if self.sent_drawings.get(device) != Some(preview) {
                    out.push(Message::Drawing {
                        device: device.clone(),
                        preview: Some(preview.clone()),
                    });
                }
            }
            for device in self.sent_drawings.keys().filter(|d| !now.contains_key(*d)) {
                out.push(Message::Drawing {
                    device: device.clone(),
                    preview: None,
                });
            }
            self.last_out = Instant::now();
            self.sent_drawings = now;
        }
        if self.until == Until::Exchanged
            && self.got_edits
            && self.seq > 0
            && self.acked == self.seq
        {
            return Ok(true);
        }
        if self.last_out.elapsed() >= HEARTBEAT {
            self.send(out, Message::Ping);
        }
        // Silence counts only while this side listens: a page whose thread was busy for a
        // while (a long frame) finds the messages that came meanwhile still queued behind
        // this step, so a gap between steps counts at most one heartbeat.
        let now = Instant::now();
        self.quiet += (now - self.last_step).min(HEARTBEAT);
        self.last_step = now;
        if self.quiet >= self.silence {
            return Err(LinkError::Broken(format!(
                "nothing from {} for {} s",
                self.peer_name,
                self.silence.as_secs()
            )));
        }
        Ok(false)
    }
}

/// Runs one connection: each side's edits to the other, as they come, until `until`.
#[cfg(not(target_arch = "wasm32"))]
pub fn run(
    link: &mut Link,
    copy: &SharedCopy,
    is_host: bool,
    conn: u64,
    until: Until,
    stop: &AtomicBool,
) -> Result<(), LinkError> {
    let mut out = Vec::new();
    let mut talk = Conversation::new(copy, is_host, conn, until, &link.peer.clone(), &mut out);
    loop {
        for m in out.drain(..) {
            link.send(&m)?;
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        if let Some(message) = link.receive()? {
            talk.take(copy, message, &mut out)?;
        }
        let done = talk.step(copy, &mut out)?;
        for m in out.drain(..) {
            link.send(&m)?;
        }
        if done {
            return Ok(());
        }
    }
}

/// Shares `copy` with the devices that connect to `listener` and pair with `code`, until
/// `stop`. Each connection runs on a thread of its own; one that fails ends alone.
#[cfg(not(target_arch = "wasm32"))]
pub fn serve(
    listener: TcpListener,
    copy: Arc<SharedCopy>,
    code: String,
    me: String,
    stop: Arc<AtomicBool>,
) -> std::io::Result<()> {
    copy.lock().set_devices(vec![me.clone()]);
    let connected = Arc::new(std::sync::Mutex::new(Vec::<(u64, String)>::new()));
    let mut next = 0u64;
    accept_until(&listener, &stop, |stream| {
        let stream = match stream {
            Ok(stream) => stream,
            Err(e) => {
                (copy.say)(&format!("a connection failed to open: {e}"));
                return;
            }
        };
        next += 1;
        let id = next;
        let (copy, code, me, stop, connected) = (
            copy.clone(),
            code.clone(),
            me.clone(),
            stop.clone(),
            connected.clone(),
        );
        std::thread::spawn(move || {
            let mut link = match Link::accept(stream, &code, &me) {
                Ok(link) => link,
                Err(e) => {
                    (copy.say)(&format!("refused a device: {e}"));
                    return;
                }
            };
            let peer = link.peer.clone();
            let list = |connected: &Vec<(u64, String)>| {
                std::iter::once(me.clone())
                    .chain(connected.iter().map(|(_, n)| n.clone()))
                    .collect::<Vec<_>>()
            };
            {
                let mut c = connected.lock().unwrap_or_else(|p| p.into_inner());
                c.push((id, peer.clone()));
                copy.lock().set_devices(list(&c));
            }
            (copy.say)(&format!("{peer} joined"));
            let result = run(&mut link, &copy, true, id, Until::Stopped, &stop);
            {
                let mut c = connected.lock().unwrap_or_else(|p| p.into_inner());
                c.retain(|(i, _)| *i != id);
                let mut s = copy.lock();
                s.set_devices(list(&c));
                s.forget_drawings_from(id);
            }
            (copy.notify)();
            match result {
                Ok(()) | Err(LinkError::Closed(_)) => (copy.say)(&format!("{peer} left")),
                Err(e) => (copy.say)(&format!("{peer} dropped: {e}")),
            }
            link.close();
        });
    })
}

/// Hands each connection `listener` takes to `each` (blocking, as accepted), until `stop`:
/// the loop of every listening thread (a sharing, the browser app's server).
#[cfg(not(target_arch = "wasm32"))]
pub fn accept_until(
    listener: &TcpListener,
    stop: &AtomicBool,
    mut each: impl FnMut(std::io::Result<std::net::TcpStream>),
) -> std::io::Result<()> {
    listener.set_nonblocking(true)?;
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let _ = stream.set_nonblocking(false);
                each(Ok(stream));
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => each(Err(e)),
        }
    }
    Ok(())
}

/// Joins the copy shared at `url` with the pairing `code`, reconnecting with backoff when the
/// network drops. With [`Until::Exchanged`] it returns once both copies have each other's
/// edits, and gives up after `patience` without a connection; otherwise it runs until `stop`.
/// A wrong code or an incompatible host ends it at once.
#[cfg(not(target_arch = "wasm32"))]
pub fn join(
    url: &str,
    copy: &SharedCopy,
    code: &str,
    me: &str,
    until: Until,
    patience: Duration,
    stop: &AtomicBool,
) -> Result<(), LinkError> {
    let mut backoff = Duration::from_millis(100);
    let mut unreachable_since: Option<Instant> = None;
    let mut was_connected = false;
    while !stop.load(Ordering::Relaxed) {
        let mut link = match Link::connect(url, code, me) {
            Ok(link) => link,
            Err(e) if e.is_lasting() => return Err(e),
            Err(e) => {
                let since = *unreachable_since.get_or_insert_with(Instant::now);
                if until == Until::Exchanged && since.elapsed() >= patience {
                    return Err(e);
                }
                std::thread::sleep(backoff);
                backoff = (backoff * 2).min(MOST_BACKOFF);
                continue;
            }
        };
        (copy.say)(&format!(
            "{} {} at {url}",
            if was_connected {
                "reconnected to"
            } else {
                "joined"
            },
            link.peer
        ));
        was_connected = true;
        unreachable_since = None;
        backoff = Duration::from_millis(100);
        let result = run(&mut link, copy, false, 0, until, stop);
        copy.lock().forget_drawings_from(0);
        (copy.notify)();
        match result {
            Ok(()) => {
                link.close();
                if until == Until::Exchanged || stop.load(Ordering::Relaxed) {
                    return Ok(());
                }
            }
            Err(e) if e.is_lasting() => return Err(e),
            Err(e) => (copy.say)(&format!("lost {}: {e}; reconnecting", link.peer)),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use geosketch_core::merge::{Mergeable, ReplicaId};

    use super::*;

    fn copy(m: Mergeable, has_scene: bool) -> SharedCopy {
        SharedCopy::in_memory(m, has_scene, Box::new(|_| {}))
    }

    /// Hands each side's messages to the other until neither has more to say. Returns
    /// whether the guest's exchange is over.
    fn talk_until_quiet(
        (host, h): (&SharedCopy, &mut Conversation),
        (guest, g): (&SharedCopy, &mut Conversation),
        to_guest: &mut Vec<Message>,
        to_host: &mut Vec<Message>,
    ) -> Result<bool, LinkError> {
        let mut done = false;
        for _ in 0..50 {
            h.step(host, to_guest)?;
            done |= g.step(guest, to_host)?;
            let (a, b) = (std::mem::take(to_guest), std::mem::take(to_host));
            if a.is_empty() && b.is_empty() {
                return Ok(done);
            }
            for m in a {
                g.take(guest, m, to_host)?;
            }
            for m in b {
                h.take(host, m, to_guest)?;
            }
        }
        panic!("the two sides never went quiet");
    }

    #[test]
    fn a_conversation_brings_both_copies_to_the_same_scene_and_ends_when_exchanged() {
        let scene = crate::shell::example_scene();
        let host = copy(
            Mergeable::from_scene(&scene, ReplicaId(1), ReplicaId(1)),
            true,
        );
        let guest = copy(Mergeable::blank(ReplicaId(2)), false);
        host.lock().set_devices(vec!["laptop".into()]);
        let (mut to_guest, mut to_host) = (Vec::new(), Vec::new());
        let mut h = Conversation::new(&host, true, 1, Until::Stopped, "tablet", &mut to_guest);
        let mut g = Conversation::new(&guest, false, 0, Until::Exchanged, "laptop", &mut to_host);
        let done = talk_until_quiet(
            (&host, &mut h),
            (&guest, &mut g),
            &mut to_guest,
            &mut to_host,
        )
        .unwrap();
        assert!(guest.lock().has_scene);
        assert_eq!(guest.lock().copy.scene(), &scene);
        assert_eq!(guest.lock().devices, vec!["laptop".to_string()]);
        assert!(
            done,
            "the guest's exchange is over once its edits are acknowledged"
        );

        // An edit on the guest reaches the host, and one on the host the guest.
        let mut mine = guest.lock().copy.clone();
        let mut edited = mine.scene().clone();
        edited.events.pop();
        mine.commit(&edited);
        assert!(guest.merge_in(&mine).unwrap());
        let mut theirs = host.lock().copy.clone();
        let mut other = theirs.scene().clone();
        other.events.truncate(1);
        theirs.commit(&other);
        assert!(host.merge_in(&theirs).unwrap());
        talk_until_quiet(
            (&host, &mut h),
            (&guest, &mut g),
            &mut to_guest,
            &mut to_host,
        )
        .unwrap();
        assert_eq!(host.lock().copy.scene(), guest.lock().copy.scene());
        assert_eq!(host.lock().copy.scene().events.len(), 1);

        // A goodbye ends the conversation; edits that do not decode end it with an error,
        // the copy as it was.
        let before = guest.lock().copy.scene().clone();
        let damaged = Message::Edits {
            seq: 9,
            upto: Default::default(),
            delta: vec![0xff; 7],
        };
        assert!(g.take(&guest, damaged, &mut to_host).is_err());
        assert_eq!(guest.lock().copy.scene(), &before);
        assert!(matches!(
            g.take(&guest, Message::Bye, &mut to_host),
            Err(LinkError::Closed(_))
        ));
    }
}
