//! The iceoryx2 side of the onboard stack: every message the processes exchange, the typed
//! catalogue of every service ([`catalogue`]), the node set-up that loads `config/iceoryx2.toml`,
//! and the helper threads that own nodes of their own.
//!
//! Messages are plain `#[repr(C)]` data of fixed size, so they travel zero-copy through shared
//! memory and can be copied into the controller's cycle inputs without allocation. A message's
//! layout is versioned by its service name (`.../v1`): a change of layout is a new name.

pub mod catalogue;
pub mod formation_messages;
pub mod helper;
pub mod messages;
pub mod node;
pub mod outbox;
pub mod radio_messages;
pub mod safe;
pub mod tactile_messages;
pub mod teleop_messages;
pub mod xview_messages;

pub use catalogue::{Message, Service};
pub use formation_messages::*;
pub use messages::*;
pub use node::{IpcError, IpcNode, IpcPublisher, Transport, open_node, quiet_iceoryx2_log};
pub use radio_messages::*;
pub use safe::{SafeReason, SafeReasons};
pub use tactile_messages::*;
pub use teleop_messages::*;
pub use xview_messages::*;
