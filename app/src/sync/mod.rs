//! Sync between devices on the local network (issue 14's live part). Built so far: the
//! channel two devices talk over ([`channel`]); the transport, the protocol and the app's
//! *Share* and *Join* come next. See `docs/design.md`, "Merging and sync".

pub mod channel;
