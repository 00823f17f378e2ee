//! Record and replay: every cycle's inputs and outputs in a compact binary file, and a replay
//! that runs the same tasks on the recorded inputs and checks the outputs bit for bit.
//!
//! File layout (little-endian): magic `ONBREC` + format version (u16), header length (u32),
//! header (JSON of [`RecordHeader`]), then frames, each a u32 length followed by the encoded
//! [`crate::ugv::UgvInputs`] and [`crate::ugv::UgvOutputs`]. A truncated last frame (a run cut
//! short by power loss) is reported, and every frame before it is still used.

pub mod codec;
pub mod file;
pub mod replay;
pub mod sink;

pub use codec::{Frame, MAX_FRAME, decode_frame, encode_frame};
pub use file::{RecordError, RecordHeader, RecordReader, RecordWriter};
pub use replay::{ReplayReport, replay};
pub use sink::RecordSink;
