//! A page's connection to the device that shares a scene: the browser's WebSocket, driven
//! from the page's one thread. The pairing, the sealing and the [`Conversation`] are the
//! desktop's; only the transport differs.
//!
//! The socket's callbacks queue what arrives and ask for a turn of the link at once (a
//! timeout of zero), so that the host's answers do not wait for the app's next frame; a timer
//! gives the link a turn twice a second for its heartbeat and its tries to reconnect. Each
//! turn takes the queue in, merges into the copy, sends what is due and wakes the app.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;
use std::time::Duration;

use wasm_bindgen::prelude::*;
use web_time::Instant;

use super::channel::{Channel, Handshake};
use super::copy::SharedCopy;
use super::link::{LinkError, guest_answered, guest_hello};
use super::protocol::{MAX_MESSAGE, Message, decode, encode};
use super::session::{Conversation, MOST_BACKOFF, Until};

/// What the socket's callbacks saw.
enum Seen {
    Open,
    Bytes(Vec<u8>),
    Text,
    Closed { code: u16, reason: String },
}

/// A browser WebSocket and the callbacks that feed its queue.
struct Socket {
    ws: web_sys::WebSocket,
    seen: Rc<RefCell<VecDeque<Seen>>>,
    // Kept alive as long as the socket; dropped with it.
    _callbacks: Vec<Closure<dyn FnMut(JsValue)>>,
}

impl Socket {
    /// Opens a socket to `url`; whatever arrives is queued, and `turn` is called.
    fn open(url: &str, turn: &js_sys::Function) -> Result<Socket, LinkError> {
        let ws = web_sys::WebSocket::new(url).map_err(|e| {
            LinkError::Refused(format!("{url:?} cannot be joined from a page ({e:?})"))
        })?;
        ws.set_binary_type(web_sys::BinaryType::Arraybuffer);
        let seen = Rc::new(RefCell::new(VecDeque::new()));
        let callback = |f: Box<dyn Fn(JsValue) -> Option<Seen>>| {
            let (seen, turn) = (Rc::clone(&seen), turn.clone());
            Closure::<dyn FnMut(JsValue)>::new(move |event: JsValue| {
                if let Some(s) = f(event) {
                    seen.borrow_mut().push_back(s);
                    // Not the turn itself: it may drop this socket, and this callback with it.
                    if let Some(w) = web_sys::window() {
                        let _ = w.set_timeout_with_callback(&turn);
                    }
                }
            })
        };
        let on_open = callback(Box::new(|_| Some(Seen::Open)));
        let on_message = callback(Box::new(|event| {
            let data = event.dyn_into::<web_sys::MessageEvent>().ok()?.data();
            Some(match data.dyn_into::<js_sys::ArrayBuffer>() {
                Ok(buffer) => Seen::Bytes(js_sys::Uint8Array::new(&buffer).to_vec()),
                Err(_) => Seen::Text,
            })
        }));
        let on_close = callback(Box::new(|event| {
            let event = event.dyn_into::<web_sys::CloseEvent>().ok()?;
            Some(Seen::Closed {
                code: event.code(),
                reason: event.reason(),
            })
        }));
        ws.set_onopen(Some(on_open.as_ref().unchecked_ref()));
        ws.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        // An error is followed by a close event, which says the rest.
        ws.set_onclose(Some(on_close.as_ref().unchecked_ref()));
        Ok(Socket {
            ws,
            seen,
            _callbacks: vec![on_open, on_message, on_close],
        })
    }

    fn next(&self) -> Option<Seen> {
        self.seen.borrow_mut().pop_front()
    }

    fn send(&self, bytes: &[u8]) -> Result<(), LinkError> {
        self.ws
            .send_with_u8_array(bytes)
            .map_err(|e| LinkError::Broken(format!("could not send ({e:?})")))
    }

    /// Closes with `code` (1000: done; 1002: a protocol error) and a reason for the other
    /// side.
    fn close(&self, code: u16, reason: &str) {
        let reason: String = reason.chars().take(60).collect();
        let _ = self.ws.close_with_code_and_reason(code, &reason);
    }
}

impl Drop for Socket {
    fn drop(&mut self) {
        self.ws.set_onopen(None);
        self.ws.set_onmessage(None);
        self.ws.set_onclose(None);
        let _ = self.ws.close();
    }
}

/// The error a close stands for: a host refusing the pairing closes with a policy code
/// (1008) and says so.
fn closed(code: u16, reason: String) -> LinkError {
    if code == 1008 && reason.contains("pairing code") {
        LinkError::Pairing
    } else if code == 1006 {
        LinkError::Broken("the sharing device cannot be reached".into())
    } else {
        LinkError::Closed(reason)
    }
}

enum State {
    /// Waiting to try again.
    Waiting { until: Instant },
    /// The socket is opening; then the hello goes out.
    Opening { socket: Socket },
    /// The hello went out; the host's answer is due.
    Pairing {
        socket: Socket,
        handshake: Handshake,
    },
    /// Paired: sealed messages both ways.
    Talking {
        socket: Socket,
        channel: Channel,
        talk: Conversation,
        peer: String,
    },
    /// Over for good (a wrong code, another protocol).
    Failed,
}

/// How often the link gets a turn when nothing arrives: its heartbeat goes every two
/// seconds, and a try to reconnect is due.
const TICK_MS: i32 = 250;

/// How long a page waits for the host before it gives the connection up. Longer than the
/// desktop's: while a page handles a stroke's input and frames, its browser may hold the
/// socket's messages back (seen: 10 s during a 16 s stroke on a software GPU), and a host
/// that closes is heard at once anyway (the socket's close).
const SILENCE: Duration = Duration::from_secs(30);

/// A page joined to a shared scene, reconnecting with backoff while the network drops.
pub struct PageLink {
    inner: Rc<RefCell<Inner>>,
    /// A turn of the link, for the socket's callbacks and the timer.
    turn: Option<Closure<dyn FnMut()>>,
    interval: Option<i32>,
}

struct Inner {
    url: String,
    code: String,
    me: String,
    copy: Arc<SharedCopy>,
    wake: Arc<dyn Fn() + Send + Sync>,
    turn: Option<js_sys::Function>,
    state: State,
    backoff: Duration,
    was_connected: bool,
    /// Why the joining ended for good, not yet handed out.
    failed: Option<LinkError>,
}

impl PageLink {
    /// Joins the scene shared at `url` (`ws://ADDRESS:PORT`) with `code`, as the device
    /// named `me`, merging into `copy`; `wake` is called when something arrived.
    pub fn join(
        url: &str,
        code: &str,
        me: &str,
        copy: Arc<SharedCopy>,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> PageLink {
        let inner = Rc::new(RefCell::new(Inner {
            url: url.to_string(),
            code: code.to_string(),
            me: me.to_string(),
            copy,
            wake,
            turn: None,
            state: State::Waiting {
                until: Instant::now(),
            },
            backoff: Duration::from_millis(100),
            was_connected: false,
            failed: None,
        }));
        let weak = Rc::downgrade(&inner);
        let turn = Closure::<dyn FnMut()>::new(move || {
            // A turn already under way (the app's, at a frame) takes the queue in itself.
            if let Some(inner) = weak.upgrade()
                && let Ok(mut i) = inner.try_borrow_mut()
            {
                i.turn();
            }
        });
        let function: js_sys::Function = turn.as_ref().unchecked_ref::<js_sys::Function>().clone();
        let interval = web_sys::window().and_then(|w| {
            w.set_interval_with_callback_and_timeout_and_arguments_0(&function, TICK_MS)
                .ok()
        });
        inner.borrow_mut().turn = Some(function);
        let link = PageLink {
            inner,
            turn: Some(turn),
            interval,
        };
        link.inner.borrow_mut().turn();
        link
    }

    /// Gives the link a turn now. Returns why the joining ended for good, once it has.
    pub fn poll(&mut self) -> Option<LinkError> {
        let mut i = self.inner.try_borrow_mut().ok()?;
        i.turn();
        i.failed.take()
    }

    /// Says goodbye and closes.
    pub fn close(&mut self) {
        let Ok(mut i) = self.inner.try_borrow_mut() else {
            return;
        };
        if let State::Talking {
            socket,
            mut channel,
            ..
        } = std::mem::replace(&mut i.state, State::Failed)
        {
            let _ = socket.send(&channel.seal(&encode(&Message::Bye)));
            socket.close(1000, "");
        }
    }
}

impl Drop for PageLink {
    fn drop(&mut self) {
        if let (Some(w), Some(id)) = (web_sys::window(), self.interval) {
            w.clear_interval_with_handle(id);
        }
        // A turn a socket asked for may still be due: the closure stays (it finds the link
        // gone and does nothing) rather than be called after it was freed.
        if let Some(turn) = self.turn.take() {
            turn.forget();
        }
    }
}

impl Inner {
    /// Takes in what arrived and sends what is due, merging into the copy; wakes the app
    /// when anything came.
    fn turn(&mut self) {
        let copy = Arc::clone(&self.copy);
        let generation = {
            let s = copy.lock();
            (s.generation, s.devices_generation, s.drawings_generation)
        };
        if let Some(e) = self.step_all(&copy) {
            self.failed = Some(e);
            (self.wake)();
        }
        let s = copy.lock();
        if (s.generation, s.devices_generation, s.drawings_generation) != generation {
            drop(s);
            (self.wake)();
        }
    }

    /// Steps until nothing more is to do now. Returns why the joining ended for good.
    fn step_all(&mut self, copy: &SharedCopy) -> Option<LinkError> {
        loop {
            let state = std::mem::replace(&mut self.state, State::Failed);
            match self.advance(state, copy) {
                Ok((state, more)) => {
                    self.state = state;
                    if !more {
                        return None;
                    }
                }
                Err(e) if e.is_lasting() => {
                    self.state = State::Failed;
                    return Some(e);
                }
                Err(e) => {
                    let before = self.was_connected;
                    copy.lock().forget_drawings_from(0);
                    (copy.notify)();
                    if before {
                        (copy.say)(&format!("lost the sharing device: {e}; reconnecting"));
                    }
                    self.state = State::Waiting {
                        until: Instant::now() + self.backoff,
                    };
                    self.backoff = (self.backoff * 2).min(MOST_BACKOFF);
                    return None;
                }
            }
        }
    }

    /// One step: the next state, and whether another step may follow at once.
    fn advance(&mut self, state: State, copy: &SharedCopy) -> Result<(State, bool), LinkError> {
        Ok(match state {
            State::Waiting { until } if Instant::now() < until => (State::Waiting { until }, false),
            State::Waiting { .. } => {
                let Some(turn) = &self.turn else {
                    return Ok((
                        State::Waiting {
                            until: Instant::now(),
                        },
                        false,
                    ));
                };
                let socket = Socket::open(&self.url, turn)?;
                (State::Opening { socket }, false)
            }
            State::Opening { socket } => match socket.next() {
                None => (State::Opening { socket }, false),
                Some(Seen::Open) => {
                    let (handshake, hello) = guest_hello(&self.code, &self.me);
                    socket.send(&hello)?;
                    (State::Pairing { socket, handshake }, true)
                }
                Some(Seen::Closed { code, reason }) => return Err(closed(code, reason)),
                Some(_) => return Err(LinkError::Broken("bytes before the opening".into())),
            },
            State::Pairing { socket, handshake } => match socket.next() {
                None => (State::Pairing { socket, handshake }, false),
                Some(Seen::Bytes(answer)) => {
                    let (mut channel, peer) = guest_answered(handshake, &answer)?;
                    let mut out = Vec::new();
                    let talk = Conversation::new(copy, false, 0, Until::Stopped, &peer, &mut out)
                        .with_silence(SILENCE);
                    for m in &out {
                        socket.send(&channel.seal(&encode(m)))?;
                    }
                    (copy.say)(&format!(
                        "{} {peer} at {}",
                        if self.was_connected {
                            "reconnected to"
                        } else {
                            "joined"
                        },
                        self.url
                    ));
                    self.was_connected = true;
                    self.backoff = Duration::from_millis(100);
                    (
                        State::Talking {
                            socket,
                            channel,
                            talk,
                            peer,
                        },
                        true,
                    )
                }
                Some(Seen::Closed { code, reason }) => return Err(closed(code, reason)),
                Some(_) => return Err(LinkError::Broken("text where bytes were due".into())),
            },
            State::Talking {
                socket,
                mut channel,
                mut talk,
                peer,
            } => {
                let mut out = Vec::new();
                let result = (|| {
                    while let Some(seen) = socket.next() {
                        match seen {
                            Seen::Bytes(sealed) if sealed.len() <= MAX_MESSAGE + 64 => {
                                let opened = channel
                                    .open(&sealed)
                                    .map_err(|e| LinkError::Broken(e.to_string()))?;
                                let message: Message =
                                    decode(&opened).map_err(LinkError::Broken)?;
                                talk.take(copy, message, &mut out)?;
                            }
                            Seen::Bytes(_) => {
                                return Err(LinkError::Broken("a message too large".into()));
                            }
                            Seen::Closed { code, reason } => return Err(closed(code, reason)),
                            Seen::Open | Seen::Text => {
                                return Err(LinkError::Broken(
                                    "the sharing device sent text, not sealed bytes".into(),
                                ));
                            }
                        }
                    }
                    talk.step(copy, &mut out)?;
                    for m in out.drain(..) {
                        socket.send(&channel.seal(&encode(&m)))?;
                    }
                    Ok(())
                })();
                if let Err(e) = result {
                    socket.close(1002, &e.to_string());
                    return Err(e);
                }
                (
                    State::Talking {
                        socket,
                        channel,
                        talk,
                        peer,
                    },
                    false,
                )
            }
            State::Failed => (State::Failed, false),
        })
    }
}
