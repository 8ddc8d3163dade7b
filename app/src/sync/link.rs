//! One connection between two devices: a WebSocket over TCP, paired and sealed
//! ([`super::channel`]), carrying [`Message`](super::protocol::Message)s ([`super::protocol`]).

#[cfg(not(target_arch = "wasm32"))]
pub use native::Link;

use super::channel::{Channel, Handshake, Role};
use super::protocol::{Answer, Hello, decode, encode};

/// Why a connection ended or never opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The other device refused: why, in its words.
    #[error("{0}")]
    Refused(String),
    /// The pairing codes differ.
    #[error("the pairing code does not match the sharing device's")]
    Pairing,
    /// The other device closed the connection.
    #[error("the other device closed the connection{}", reason_text(.0))]
    Closed(String),
    /// The network or the other device failed.
    #[error("{0}")]
    Broken(String),
}

fn reason_text(reason: &str) -> String {
    if reason.is_empty() {
        String::new()
    } else {
        format!(": {reason}")
    }
}

impl LinkError {
    /// Whether trying again later may work (the network dropped), or not (the code is wrong,
    /// the versions differ).
    pub fn is_lasting(&self) -> bool {
        matches!(self, LinkError::Refused(_) | LinkError::Pairing)
    }
}

/// A guest's opening: the handshake it finishes with, and the [`Hello`] to send first, in
/// the clear.
pub fn guest_hello(code: &str, me: &str) -> (Handshake, Vec<u8>) {
    let handshake = Handshake::start(code, Role::Guest);
    let hello = encode(&Hello::new(me, handshake.message()));
    (handshake, hello)
}

/// A guest reading the host's [`Answer`]: the sealed channel, and the host's name. From then
/// on the guest speaks first, sealed.
pub fn guest_answered(handshake: Handshake, answer: &[u8]) -> Result<(Channel, String), LinkError> {
    let hello = match decode(answer).map_err(LinkError::Broken)? {
        Answer::Welcome(hello) => hello,
        Answer::Refused(why) => return Err(LinkError::Refused(why)),
    };
    if let Some(why) = hello.incompatibility() {
        return Err(LinkError::Refused(why));
    }
    let channel = handshake
        .finish(&hello.exchange)
        .map_err(|e| LinkError::Broken(e.to_string()))?;
    Ok((channel, hello.device))
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    //! The desktop's connection: tungstenite over a blocking TCP stream.

    use std::io::ErrorKind;
    use std::net::{TcpStream, ToSocketAddrs as _};
    use std::sync::Mutex;
    use std::time::Duration;

    use tungstenite::protocol::frame::CloseFrame;
    use tungstenite::protocol::frame::coding::CloseCode;
    use tungstenite::protocol::{WebSocket, WebSocketConfig};

    use super::{LinkError, guest_answered, guest_hello};
    use crate::sync::channel::{Channel, Handshake, Role};
    use crate::sync::protocol::{Answer, Hello, MAX_HELLO, MAX_MESSAGE, Message, decode, encode};

    /// How long the opening of a connection may take, and a blocked send.
    const PATIENCE: Duration = Duration::from_secs(5);

    /// How long a host waits for each message of a guest's opening: longer than a guest
    /// waits for the host, because a page answers from its one thread, which a first frame
    /// can hold for seconds on a slow device (seen: over 5 s on a software GPU).
    const OPENING: Duration = Duration::from_secs(15);

    /// How long [`Link::receive`] waits for a message.
    const TICK: Duration = Duration::from_millis(8);

    /// What a host waits after a pairing that failed, one failure at a time across every
    /// connection: a stranger guessing the code gets two tries a second.
    const PENALTY: Duration = Duration::from_millis(500);

    static FAILURES: Mutex<()> = Mutex::new(());

    fn broken(what: &str, e: impl std::fmt::Display) -> LinkError {
        LinkError::Broken(format!("{what}: {e}"))
    }

    fn config(limit: usize) -> WebSocketConfig {
        WebSocketConfig::default()
            .max_message_size(Some(limit))
            .max_frame_size(Some(limit))
    }

    /// An open, paired connection.
    pub struct Link {
        socket: WebSocket<TcpStream>,
        channel: Channel,
        /// The other device's name.
        pub peer: String,
        /// A message read during the opening, not yet handed out.
        pending: Option<Message>,
    }

    impl Link {
        /// Opens a connection to the host at `url` (`ws://ADDRESS:PORT`) with the pairing `code`,
        /// as the device named `me`.
        pub fn connect(url: &str, code: &str, me: &str) -> Result<Link, LinkError> {
            let address = url
                .strip_prefix("ws://")
                .ok_or_else(|| {
                    LinkError::Refused(format!("{url:?} is not a ws://ADDRESS:PORT address"))
                })?
                .split('/')
                .next()
                .unwrap_or_default();
            let addresses: Vec<_> = address
                .to_socket_addrs()
                .map_err(|e| {
                    LinkError::Refused(format!("{url:?} is not an address to join ({e})"))
                })?
                .collect();
            let mut last = None;
            let mut stream = None;
            for a in &addresses {
                match TcpStream::connect_timeout(a, PATIENCE) {
                    Ok(s) => {
                        stream = Some(s);
                        break;
                    }
                    Err(e) => last = Some(e),
                }
            }
            let stream = stream.ok_or_else(|| {
                broken(
                    &format!("could not reach {address}"),
                    last.map_or("no address".to_string(), |e| e.to_string()),
                )
            })?;
            prepare(&stream, PATIENCE)?;
            let (mut socket, _) =
                tungstenite::client::client_with_config(url, stream, Some(config(MAX_MESSAGE)))
                    .map_err(|e| broken("the sharing device did not answer as one", e))?;
            let (handshake, hello) = guest_hello(code, me);
            send_plain(&mut socket, &hello)?;
            let (channel, host) = guest_answered(handshake, &read_plain(&mut socket)?)?;
            Link::opened(socket, channel, host, None)
        }

        /// Takes a connection a guest opened, as the host named `me` with the pairing `code`. The
        /// guest's first sealed message must open: a guest with another code gets nothing.
        pub fn accept(stream: TcpStream, code: &str, me: &str) -> Result<Link, LinkError> {
            prepare(&stream, OPENING)?;
            // Until the pairing holds, only small messages.
            let mut socket = tungstenite::accept_with_config(stream, Some(config(MAX_HELLO)))
                .map_err(|e| broken("not a WebSocket", e))?;
            let hello: Hello = decode(&read_plain(&mut socket)?).map_err(LinkError::Broken)?;
            if let Some(why) = hello.incompatibility() {
                let _ = send_plain(&mut socket, &encode(&Answer::Refused(why.clone())));
                let _ = socket.close(None);
                let _ = socket.flush();
                return Err(LinkError::Refused(why));
            }
            let handshake = Handshake::start(code, Role::Host);
            send_plain(
                &mut socket,
                &encode(&Answer::Welcome(Hello::new(me, handshake.message()))),
            )?;
            let mut channel = handshake
                .finish(&hello.exchange)
                .map_err(|e| LinkError::Broken(e.to_string()))?;
            socket.set_config(|c| *c = config(MAX_MESSAGE));
            let first = read_plain(&mut socket)?;
            let Ok(opened) = channel.open(&first) else {
                let _penalty = FAILURES.lock();
                std::thread::sleep(PENALTY);
                let _ = socket.close(Some(CloseFrame {
                    code: CloseCode::Policy,
                    reason: "the pairing code does not match".into(),
                }));
                let _ = socket.flush();
                return Err(LinkError::Pairing);
            };
            let first: Message = decode(&opened).map_err(LinkError::Broken)?;
            Link::opened(socket, channel, hello.device, Some(first))
        }

        /// The link once paired: reads wait a tick from now on.
        fn opened(
            socket: WebSocket<TcpStream>,
            channel: Channel,
            peer: String,
            pending: Option<Message>,
        ) -> Result<Link, LinkError> {
            socket
                .get_ref()
                .set_read_timeout(Some(TICK))
                .map_err(|e| broken("the network", e))?;
            Ok(Link {
                socket,
                channel,
                peer,
                pending,
            })
        }

        /// Seals and sends a message.
        pub fn send(&mut self, message: &Message) -> Result<(), LinkError> {
            let sealed = self.channel.seal(&encode(message));
            send_plain(&mut self.socket, &sealed)
        }

        /// The next message, or `None` when none came for a moment. A message that does not open
        /// or decode ends the connection.
        pub fn receive(&mut self) -> Result<Option<Message>, LinkError> {
            if let Some(m) = self.pending.take() {
                return Ok(Some(m));
            }
            let sealed = match self.socket.read() {
                Ok(tungstenite::Message::Binary(b)) => b,
                Ok(tungstenite::Message::Close(frame)) => {
                    let _ = self.socket.flush();
                    return Err(closed(frame));
                }
                Ok(tungstenite::Message::Text(_)) => {
                    return Err(self.fail("the other device sent text, not sealed bytes"));
                }
                Ok(_) => return Ok(None), // Ping and pong frames: the library answers them.
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(broken("the connection failed", e)),
            };
            let opened = match self.channel.open(&sealed) {
                Ok(o) => o,
                Err(e) => return Err(self.fail(&e.to_string())),
            };
            match decode(&opened) {
                Ok(m) => Ok(Some(m)),
                Err(e) => Err(self.fail(&e)),
            }
        }

        /// Closes the connection, telling the other device why.
        fn fail(&mut self, why: &str) -> LinkError {
            let reason: String = why.chars().take(100).collect();
            let _ = self.socket.close(Some(CloseFrame {
                code: CloseCode::Protocol,
                reason: reason.clone().into(),
            }));
            let _ = self.socket.flush();
            LinkError::Broken(why.to_string())
        }

        /// Says goodbye and closes.
        pub fn close(mut self) {
            let _ = self.send(&Message::Bye);
            let _ = self.socket.close(None);
            let _ = self.socket.flush();
        }
    }

    fn prepare(stream: &TcpStream, wait: Duration) -> Result<(), LinkError> {
        let setup = || -> std::io::Result<()> {
            stream.set_nodelay(true)?;
            stream.set_read_timeout(Some(wait))?;
            stream.set_write_timeout(Some(wait))
        };
        setup().map_err(|e| broken("the network", e))
    }

    fn send_plain(socket: &mut WebSocket<TcpStream>, bytes: &[u8]) -> Result<(), LinkError> {
        socket
            .send(tungstenite::Message::Binary(bytes.to_vec().into()))
            .map_err(|e| broken("could not send", e))
    }

    /// The error a close frame stands for.
    fn closed(frame: Option<CloseFrame>) -> LinkError {
        match frame {
            Some(f) if f.code == CloseCode::Policy && f.reason.contains("pairing code") => {
                LinkError::Pairing
            }
            Some(f) => LinkError::Closed(f.reason.to_string()),
            None => LinkError::Closed(String::new()),
        }
    }

    /// The next binary message, waiting as long as the socket's read timeout.
    fn read_plain(socket: &mut WebSocket<TcpStream>) -> Result<Vec<u8>, LinkError> {
        loop {
            match socket.read() {
                Ok(tungstenite::Message::Binary(b)) => return Ok(b.to_vec()),
                Ok(tungstenite::Message::Close(frame)) => return Err(closed(frame)),
                Ok(tungstenite::Message::Text(_)) => {
                    return Err(LinkError::Broken("text where bytes were due".into()));
                }
                Ok(_) => {}
                Err(e) => return Err(broken("the other device did not answer", e)),
            }
        }
    }
}
