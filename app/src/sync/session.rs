//! Sharing a copy ([`serve`]) and joining one ([`join`]): the loop each connection runs on
//! both sides, and reconnection.

use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use geosketch_core::merge::Versions;

use super::copy::SharedCopy;
use super::link::{Link, LinkError};
use super::protocol::{Message, Preview};

/// Send a [`Message::Ping`] when nothing was sent for this long.
const HEARTBEAT: Duration = Duration::from_secs(2);

/// Give a connection up when nothing came for this long.
const SILENCE: Duration = Duration::from_secs(10);

/// The longest wait between tries to reconnect.
const MOST_BACKOFF: Duration = Duration::from_secs(5);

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

/// Runs one connection: each side's edits to the other, as they come, until `until`.
pub fn run(
    link: &mut Link,
    copy: &SharedCopy,
    is_host: bool,
    conn: u64,
    until: Until,
    stop: &AtomicBool,
) -> Result<(), LinkError> {
    let (versions, _) = copy.versions();
    link.send(&Message::Versions(versions))?;
    // What the other side has seen, once it said, and what it was last sent.
    let mut peer: Option<Versions> = None;
    let mut sent_generation = u64::MAX;
    let mut sent_devices = 0;
    let (mut seq, mut acked) = (0u64, 0u64);
    let mut got_edits = false;
    // The drawings this connection last sent, and when.
    let mut sent_drawings: std::collections::BTreeMap<String, Preview> = Default::default();
    let mut drawings_generation = 0;
    let (mut last_in, mut last_out) = (Instant::now(), Instant::now());
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        if let Some(message) = link.receive()? {
            last_in = Instant::now();
            match message {
                Message::Versions(v) => peer = Some(v),
                Message::Edits {
                    seq: theirs,
                    upto,
                    delta,
                } => {
                    let changed = copy
                        .take_in(&delta)
                        .map_err(|e| LinkError::Broken(format!("{e:#}")))?;
                    link.send(&Message::Ack(theirs))?;
                    last_out = Instant::now();
                    if changed {
                        (copy.say)(&format!("merged edits from {}", link.peer));
                    }
                    if let Some(p) = &mut peer {
                        p.join(&upto);
                    }
                    got_edits = true;
                }
                Message::Ack(n) => acked = acked.max(n),
                Message::Ping => {}
                Message::Devices(d) => {
                    if !is_host {
                        copy.lock().set_devices(d);
                        (copy.notify)();
                    }
                }
                Message::Drawing { device, preview } => {
                    if copy.lock().set_drawing(&device, preview, Some(conn)) {
                        (copy.notify)();
                    }
                }
                Message::Bye => return Err(LinkError::Closed(String::new())),
            }
        }
        // Edits the other side lacks; the first answer to its versions goes even when empty,
        // so that it knows the exchange is done.
        if let Some(p) = &mut peer {
            let generation = copy.lock().generation;
            if generation != sent_generation {
                let (delta, upto) = copy.delta_since(p);
                if upto.is_ahead_of(p) || sent_generation == u64::MAX {
                    seq += 1;
                    link.send(&Message::Edits {
                        seq,
                        upto: upto.clone(),
                        delta,
                    })?;
                    last_out = Instant::now();
                    p.join(&upto);
                }
                // Photos past one message's share go in the next: until then this
                // generation is not done.
                let (all, _) = copy.versions();
                sent_generation = if all.is_ahead_of(p) {
                    PHOTOS_PENDING
                } else {
                    generation
                };
            }
        }
        if is_host {
            let (generation, devices) = {
                let s = copy.lock();
                (s.devices_generation, s.devices.clone())
            };
            if generation != sent_devices {
                link.send(&Message::Devices(devices))?;
                last_out = Instant::now();
                sent_devices = generation;
            }
        }
        // What the devices draw, to the others (never back to where it came from).
        let drawings = {
            let s = copy.lock();
            (s.drawings_generation != drawings_generation).then(|| {
                drawings_generation = s.drawings_generation;
                s.drawings
                    .iter()
                    .filter(|(_, (_, from))| *from != Some(conn))
                    .map(|(d, (p, _))| (d.clone(), p.clone()))
                    .collect::<std::collections::BTreeMap<_, _>>()
            })
        };
        if let Some(now) = drawings {
            for (device, preview) in &now {
                if sent_drawings.get(device) != Some(preview) {
                    link.send(&Message::Drawing {
                        device: device.clone(),
                        preview: Some(preview.clone()),
                    })?;
                }
            }
            for device in sent_drawings.keys().filter(|d| !now.contains_key(*d)) {
                link.send(&Message::Drawing {
                    device: device.clone(),
                    preview: None,
                })?;
            }
            last_out = Instant::now();
            sent_drawings = now;
        }
        if until == Until::Exchanged && got_edits && seq > 0 && acked == seq {
            return Ok(());
        }
        if last_out.elapsed() >= HEARTBEAT {
            link.send(&Message::Ping)?;
            last_out = Instant::now();
        }
        if last_in.elapsed() >= SILENCE {
            return Err(LinkError::Broken(format!(
                "nothing from {} for {} s",
                link.peer,
                SILENCE.as_secs()
            )));
        }
    }
}

/// Shares `copy` with the devices that connect to `listener` and pair with `code`, until
/// `stop`. Each connection runs on a thread of its own; one that fails ends alone.
pub fn serve(
    listener: TcpListener,
    copy: Arc<SharedCopy>,
    code: String,
    me: String,
    stop: Arc<AtomicBool>,
) -> std::io::Result<()> {
    listener.set_nonblocking(true)?;
    copy.lock().set_devices(vec![me.clone()]);
    let connected = Arc::new(std::sync::Mutex::new(Vec::<(u64, String)>::new()));
    let mut next = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let stream = match listener.accept() {
            Ok((stream, _)) => stream,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Err(e) => {
                (copy.say)(&format!("a connection failed to open: {e}"));
                continue;
            }
        };
        let _ = stream.set_nonblocking(false);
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
    }
    Ok(())
}

/// Joins the copy shared at `url` with the pairing `code`, reconnecting with backoff when the
/// network drops. With [`Until::Exchanged`] it returns once both copies have each other's
/// edits, and gives up after `patience` without a connection; otherwise it runs until `stop`.
/// A wrong code or an incompatible host ends it at once.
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
