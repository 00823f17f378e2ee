//! Record and replay of any task graph: what every endpoint read and the loop's own slots at the
//! start of each cycle (the sources), and what every endpoint took at its end (the sinks), in a
//! checksummed binary file ([`format`]); replay runs the same tasks on the sources and compares
//! the sinks bit for bit ([`replay`]).

pub mod format;
pub mod reader;
pub mod replay;
pub mod writer;

pub use format::SectionHeader;
pub use reader::{RecordReadError, RecordReader};
pub use replay::{ReplayReport, SectionReplay, replay};
pub use writer::{RecordSink, RecordSummary, RecordWriteError};
