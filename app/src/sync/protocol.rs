//! What two devices say to each other, and in what order.
//!
//! 1. The guest opens a WebSocket and sends a [`Hello`] in the clear: this protocol's name and
//!    version, its device name and its half of the pairing exchange.
//! 2. The host answers [`Answer::Welcome`] with its own [`Hello`], or [`Answer::Refused`]
//!    with a sentence to show (another protocol version, say), and closes.
//! 3. From then on every message is a [`Message`], sealed by the [`Channel`] both built from
//!    the pairing code. The guest speaks first; a host that cannot open that message (the
//!    codes differ) closes the connection having sent nothing of the scene.
//! 4. Each side sends the [`Versions`] of its copy; each answers with the edits the other
//!    lacks ([`Message::Edits`]), and then with any edit it makes or takes in later. Edits are
//!    journalled before they are acknowledged ([`Message::Ack`]).
//!
//! [`Channel`]: super::channel::Channel

use geosketch_core::Scene;
use geosketch_core::event::EventKind;
use geosketch_core::material::MaterialId;
use geosketch_core::merge::Versions;
use serde::{Deserialize, Serialize};

/// The name this protocol goes by in a [`Hello`].
pub const PROTOCOL: &str = "geosketch sync";

/// This build's version of the protocol; peers with another one are refused (2: edits
/// name the alternative they belong to).
pub const VERSION: u32 = 2;

/// The largest message (and WebSocket frame) a device takes: far beyond a whole scene's
/// edits (a 60-event scene with 22,500 pen points is about 60 KB), small enough that a
/// stranger cannot make a device hold much.
pub const MAX_MESSAGE: usize = 16 << 20;

/// The largest [`Hello`] a host reads before the pairing: a stranger's first message is
/// small or refused.
pub const MAX_HELLO: usize = 4 << 10;

/// A device's first message, in the clear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// [`PROTOCOL`].
    pub protocol: String,
    /// [`VERSION`].
    pub version: u32,
    /// The app's version, for messages.
    pub app: String,
    /// The device's name, shown to the others (`laptop`, `tablet`).
    pub device: String,
    /// This side's message of the pairing exchange.
    pub exchange: Vec<u8>,
}

impl Hello {
    /// A hello from this build.
    pub fn new(device: &str, exchange: &[u8]) -> Hello {
        Hello {
            protocol: PROTOCOL.into(),
            version: VERSION,
            app: env!("CARGO_PKG_VERSION").into(),
            device: device.chars().take(64).collect(),
            exchange: exchange.to_vec(),
        }
    }

    /// Why this build cannot talk to the device that sent `self`, if it cannot.
    pub fn incompatibility(&self) -> Option<String> {
        if self.protocol != PROTOCOL {
            return Some(format!(
                "the other side is not a geosketch device (it speaks {:?})",
                self.protocol.chars().take(40).collect::<String>()
            ));
        }
        (self.version != VERSION).then(|| {
            format!(
                "the other device runs geosketch {} with sync protocol {}, this one {} with protocol {VERSION}: update the older one",
                self.app.chars().take(20).collect::<String>(),
                self.version,
                env!("CARGO_PKG_VERSION"),
            )
        })
    }
}

/// The host's answer to a [`Hello`], in the clear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Answer {
    /// Go on with the pairing.
    Welcome(Hello),
    /// No: why, to show.
    Refused(String),
}

/// A sealed message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Message {
    /// How far the sender's copy has seen each replica's edits.
    Versions(Versions),
    /// Edits the receiver lacks ([`geosketch_core::merge::Mergeable::delta_since`]); `upto`
    /// is what the sender had seen when it made them, and `seq` numbers them for the
    /// [`Message::Ack`].
    Edits {
        /// The sender's number for these edits, from 1.
        seq: u64,
        /// What the sender's copy had seen.
        upto: Versions,
        /// The edits.
        delta: Vec<u8>,
    },
    /// The edits numbered up to this one are journalled and merged: they survive the
    /// receiver being killed.
    Ack(u64),
    /// Still here (sent when nothing else was for a while).
    Ping,
    /// The devices sharing the scene, the host first (the host sends it as they come and
    /// go).
    Devices(Vec<String>),
    /// The sender is leaving.
    Bye,
    /// What `device` is drawing now: the event its stroke would make were the pen lifted
    /// now, or `None` once it is not drawing. The stroke itself arrives as edits when the pen
    /// lifts.
    Drawing {
        /// The drawing device.
        device: String,
        /// The event it would make.
        preview: Option<Preview>,
    },
}

/// An event being drawn, with its materials named (each device numbers them its own way).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preview {
    /// The event; its material ids index `materials`.
    pub kind: EventKind,
    /// The names of the materials it uses.
    pub materials: Vec<String>,
}

impl Preview {
    /// The preview of `kind`, whose materials are `scene`'s.
    pub fn of(kind: &EventKind, scene: &Scene) -> Preview {
        let mut kind = kind.clone();
        let mut materials: Vec<String> = Vec::new();
        for m in kind.materials_mut() {
            let name = scene
                .materials
                .get(m.0 as usize)
                .map(|x| x.name.clone())
                .unwrap_or_default();
            let at = materials
                .iter()
                .position(|n| *n == name)
                .unwrap_or_else(|| {
                    materials.push(name);
                    materials.len() - 1
                });
            *m = MaterialId(at as u32);
        }
        Preview { kind, materials }
    }

    /// The event in `scene`'s numbering of materials; `None` if it names one the scene lacks.
    pub fn kind_in(&self, scene: &Scene) -> Option<EventKind> {
        let mut kind = self.kind.clone();
        for m in kind.materials_mut() {
            let name = self.materials.get(m.0 as usize)?;
            *m = scene.material_named(name)?;
        }
        Some(kind)
    }
}

/// Bytes of a message, to seal.
pub fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    // Serialising plain data into a vector does not fail.
    postcard::to_stdvec(message).unwrap_or_default()
}

/// The message `bytes` hold; anything else is an error, never a panic.
pub fn decode<'a, T: Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, String> {
    postcard::from_bytes(bytes).map_err(|e| format!("a message that does not decode ({e})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_garbage_is_an_error() {
        let mut v = Versions::default();
        v.clocks.insert(geosketch_core::merge::ReplicaId(7), 42);
        v.photos.insert(99);
        let messages = [
            Message::Versions(v.clone()),
            Message::Edits {
                seq: 3,
                upto: v,
                delta: vec![1, 2, 3],
            },
            Message::Ack(3),
            Message::Ping,
            Message::Devices(vec!["laptop".into(), "tablet".into()]),
            Message::Bye,
        ];
        for m in &messages {
            assert_eq!(&decode::<Message>(&encode(m)).unwrap(), m);
        }
        // Every prefix of a message, and random bytes, decode to an error or to some message,
        // never a panic.
        let bytes = encode(&messages[1]);
        for n in 0..bytes.len() {
            let _ = decode::<Message>(&bytes[..n]);
        }
        let mut x = 0x2545_f491_u32;
        for _ in 0..2000 {
            let junk: Vec<u8> = (0..(x % 40))
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    x as u8
                })
                .collect();
            let _ = decode::<Message>(&junk);
            let _ = decode::<Hello>(&junk);
        }
    }

    #[test]
    fn a_peer_of_another_protocol_or_version_is_told_why() {
        let ours = Hello::new("laptop", b"x");
        assert_eq!(ours.incompatibility(), None);
        let newer = Hello {
            version: VERSION + 1,
            ..ours.clone()
        };
        let why = newer.incompatibility().unwrap();
        assert!(why.contains("update the older one"), "{why}");
        let stranger = Hello {
            protocol: "chat".into(),
            ..ours
        };
        assert!(
            stranger
                .incompatibility()
                .unwrap()
                .contains("not a geosketch")
        );
    }
}
