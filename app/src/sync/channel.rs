//! The channel two devices talk over: a password-authenticated key exchange (symmetric
//! SPAKE2 over Ed25519) from the pairing code, then every message sealed with
//! ChaCha20-Poly1305.
//!
//! - A peer without the pairing code learns nothing of it from the exchange and can make one
//!   guess per connection; its first sealed message fails to open, and the connection ends.
//! - Each direction numbers its messages from 0; the nonce is the sender's role and that
//!   number, never sent. A message dropped, replayed, reordered, reflected back to its sender
//!   or altered on the way fails to open.
//! - The transport below (TCP, WebSocket) is ordered and reliable, so a failure to open is an
//!   attack or a bug, and ends the connection: the peers reconnect and catch up.

use chacha20poly1305::aead::Aead as _;
use chacha20poly1305::{ChaCha20Poly1305, KeyInit as _, Nonce};
use spake2::{Ed25519Group, Identity, Password, Spake2};

/// What the exchange binds the key to: this protocol and its version.
const IDENTITY: &[u8] = b"geosketch sync 1";

/// Which side of a connection a device is: the one that shares the scene, or one that joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The device that shares and listens.
    Host,
    /// A device that joins.
    Guest,
}

impl Role {
    fn byte(self) -> u8 {
        match self {
            Role::Host => 1,
            Role::Guest => 2,
        }
    }

    fn other(self) -> Role {
        match self {
            Role::Host => Role::Guest,
            Role::Guest => Role::Host,
        }
    }
}

/// Why a channel failed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ChannelError {
    /// The peer's exchange message is not one.
    #[error("the other device's pairing message is damaged")]
    Exchange,
    /// A message did not open: the pairing codes differ, or it was altered, replayed or
    /// reordered.
    #[error(
        "a message from the other device did not open: the pairing codes differ, or the connection was tampered with"
    )]
    Open,
}

/// A pairing code: eight random digits, in two groups of four (`1234-5678`), to read out or
/// type. With the exchange, a stranger guessing it has one chance in 10^8 per try.
pub fn pairing_code() -> String {
    let mut bytes = [0u8; 8];
    // Without the system's randomness there is no safe code; the sharing fails before it
    // starts rather than use a guessable one.
    if getrandom::fill(&mut bytes).is_err() {
        return String::new();
    }
    let n = u64::from_le_bytes(bytes) % 100_000_000;
    format!("{:04}-{:04}", n / 10_000, n % 10_000)
}

/// The code as the exchange takes it: its digits only, so `1234-5678`, `1234 5678` and
/// `12345678` pair alike.
fn normalised(code: &str) -> Vec<u8> {
    code.bytes().filter(u8::is_ascii_alphanumeric).collect()
}

/// The first half of the exchange: send [`Handshake::message`], then finish with the peer's.
pub struct Handshake {
    state: Spake2<Ed25519Group>,
    message: Vec<u8>,
    role: Role,
}

impl Handshake {
    /// Starts the exchange for `role` with the pairing code.
    pub fn start(code: &str, role: Role) -> Handshake {
        let (state, message) = Spake2::<Ed25519Group>::start_symmetric(
            &Password::new(normalised(code)),
            &Identity::new(IDENTITY),
        );
        Handshake {
            state,
            message,
            role,
        }
    }

    /// The message to send to the peer.
    pub fn message(&self) -> &[u8] {
        &self.message
    }

    /// The channel, from the peer's exchange message. A wrong code is not noticed here but at
    /// the first message opened.
    pub fn finish(self, peer: &[u8]) -> Result<Channel, ChannelError> {
        let key = self
            .state
            .finish(peer)
            .map_err(|_| ChannelError::Exchange)?;
        let cipher = ChaCha20Poly1305::new_from_slice(&key).map_err(|_| ChannelError::Exchange)?;
        Ok(Channel {
            cipher,
            role: self.role,
            sent: 0,
            received: 0,
        })
    }
}

/// An open channel: seals what this device sends, opens what the peer sent, in order.
pub struct Channel {
    cipher: ChaCha20Poly1305,
    role: Role,
    sent: u64,
    received: u64,
}

fn nonce(role: Role, n: u64) -> Nonce {
    let mut bytes = [0u8; 12];
    bytes[0] = role.byte();
    bytes[4..].copy_from_slice(&n.to_be_bytes());
    Nonce::from(bytes)
}

impl Channel {
    /// Seals the next message to send.
    pub fn seal(&mut self, message: &[u8]) -> Vec<u8> {
        let n = nonce(self.role, self.sent);
        self.sent += 1;
        // Sealing fails only for messages beyond 256 GiB.
        self.cipher.encrypt(&n, message).unwrap_or_default()
    }

    /// Opens the next message the peer sent; any other bytes are an error, and the channel
    /// should then be closed.
    pub fn open(&mut self, sealed: &[u8]) -> Result<Vec<u8>, ChannelError> {
        let n = nonce(self.role.other(), self.received);
        let message = self
            .cipher
            .decrypt(&n, sealed)
            .map_err(|_| ChannelError::Open)?;
        self.received += 1;
        Ok(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(host_code: &str, guest_code: &str) -> (Channel, Channel) {
        let host = Handshake::start(host_code, Role::Host);
        let guest = Handshake::start(guest_code, Role::Guest);
        let (hm, gm) = (host.message().to_vec(), guest.message().to_vec());
        (host.finish(&gm).unwrap(), guest.finish(&hm).unwrap())
    }

    #[test]
    fn devices_with_one_code_talk_both_ways() {
        let (mut host, mut guest) = pair("1234-5678", "1234 5678");
        for k in 0..5u8 {
            let to_guest = host.seal(&[k; 40]);
            assert_ne!(&to_guest[..40], &[k; 40][..], "sealed, not plain");
            assert_eq!(guest.open(&to_guest).unwrap(), vec![k; 40]);
            let to_host = guest.seal(b"edits");
            assert_eq!(host.open(&to_host).unwrap(), b"edits");
        }
    }

    #[test]
    fn a_wrong_code_opens_nothing() {
        let (mut host, mut guest) = pair("1234-5678", "1234-5679");
        assert_eq!(guest.open(&host.seal(b"scene")), Err(ChannelError::Open));
        assert_eq!(host.open(&guest.seal(b"edits")), Err(ChannelError::Open));
    }

    #[test]
    fn altered_replayed_reordered_or_reflected_messages_do_not_open() {
        let (mut host, mut guest) = pair("code", "code");
        let first = host.seal(b"first");
        let second = host.seal(b"second");
        // Altered.
        let mut bent = first.clone();
        bent[2] ^= 1;
        assert!(guest.open(&bent).is_err());
        // Out of order.
        assert!(guest.open(&second).is_err());
        assert_eq!(guest.open(&first).unwrap(), b"first");
        // Replayed.
        assert!(guest.open(&first).is_err());
        assert_eq!(guest.open(&second).unwrap(), b"second");
        // Reflected back to its sender.
        let mine = host.seal(b"third");
        assert!(host.open(&mine).is_err());
        // A damaged exchange message is refused.
        let h = Handshake::start("code", Role::Host);
        assert!(h.finish(b"short").is_err());
    }

    #[test]
    fn pairing_codes_are_eight_digits_and_differ() {
        let codes: Vec<String> = (0..20).map(|_| pairing_code()).collect();
        for c in &codes {
            assert_eq!(c.len(), 9, "{c}");
            assert!(
                c.chars().enumerate().all(|(i, ch)| if i == 4 {
                    ch == '-'
                } else {
                    ch.is_ascii_digit()
                }),
                "{c}"
            );
        }
        let distinct: std::collections::BTreeSet<_> = codes.iter().collect();
        assert!(distinct.len() > 15, "{codes:?}");
    }
}
