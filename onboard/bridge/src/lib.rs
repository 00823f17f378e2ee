//! The Zenoh bridge (issue 15): chosen iceoryx2 services of one robot go to the operator
//! station over Zenoh and the operator's commands come back, in a process of its own
//! (`onboard bridge`).
//!
//! - Out: `tradr/{robot}/{service}`, the message as JSON (`application/json`) with an attachment
//!   `{"bridge_rx_unix_ns": N}`; the camera as JPEG (`image/jpeg`) with its header JSON (plus
//!   `bridge_rx_unix_ns`) as the attachment. Each at most at its `max_rate_hz`, the newest.
//! - In: `tradr/{robot}/operator_command`, JSON parsed and checked (`is_valid`) before it is
//!   published on iceoryx2; refusals are counted.
//! - Gate (simulation): with `[link] gate`, nothing passes either way while the newest
//!   RadioSample says the link is down, so the station's silence is the simulated link's loss.
//!
//! Why the `zenoh` crate and not iceoryx2's own tunnel: `iceoryx2-tunnel` 0.8 is built against
//! iceoryx2 0.8 and does not work with the iceoryx2 0.10 the workspace uses; it would also carry
//! the raw `#[repr(C)]` bytes, where the contract with the station is JSON and JPEG. The bridge
//! uses Zenoh's synchronous API (`zenoh::Wait`); Zenoh runs its own threads, we start no async
//! runtime.

pub mod bridge;
pub mod camera;
pub mod clock;
pub mod command;
pub mod config;
pub mod counters;
pub mod error;
pub mod gate;
pub mod inbound;
pub mod out;
pub mod rate;
pub mod session;

pub use bridge::Bridge;
pub use config::BridgeConfig;
pub use counters::{Counters, Report};
pub use error::BridgeError;
pub use rate::RateLimiter;
