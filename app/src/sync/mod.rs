//! Sync between devices on the local network: a copy of a scene shared by one device and
//! joined by others, every edit merged both ways as it is made.
//!
//! - [`channel`]: the pairing exchange and the sealed channel.
//! - [`protocol`]: the messages and their order.
//! - [`link`]: one connection, a WebSocket carrying sealed messages (in a page, `page`: the
//!   browser's WebSocket).
//! - [`copy`]: the copy connections merge into, its file and its journal.
//! - [`session`]: sharing, joining, reconnecting.
//! - [`live`]: *Share* and *Join* in the app.
//!
//! See `docs/design.md`, "Merging and sync", for the design and the threat model.

pub mod channel;
pub mod copy;
pub mod link;
pub mod live;
#[cfg(target_arch = "wasm32")]
pub mod page;
pub mod protocol;
pub mod session;
