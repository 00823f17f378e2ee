//! Robot -> station, the camera: the newest frame compressed to JPEG (`image/jpeg`), its header
//! JSON with the bridge's receive time as the attachment. Not a loop port, so not in `visit`.

use iceoryx2::port::subscriber::Subscriber;
use image::ExtendedColorType;
use image::codecs::jpeg::JpegEncoder;
use ipc::catalogue::CAMERA_FRAME;
use ipc::{CameraFrameMsg, IpcNode, Transport};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::pubsub::Publisher;

use crate::counters::Counters;
use crate::error::BridgeError;
use crate::out::{GateState, OutPort, admit, declare_publisher, drain, put};
use crate::rate::RateLimiter;

/// Compresses the used pixels of `frame` into `out` (cleared first) at `quality` (1..=100).
pub fn encode_jpeg(frame: &CameraFrameMsg, quality: u8, out: &mut Vec<u8>) -> Result<(), String> {
    let pixels = frame.pixels().ok_or_else(|| {
        format!(
            "{} × {} px exceeds the frame's buffer",
            frame.width, frame.height
        )
    })?;
    out.clear();
    JpegEncoder::new_with_quality(&mut *out, quality)
        .encode(pixels, frame.width, frame.height, ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())
}

/// The attachment of a camera sample: the frame's header JSON plus `bridge_rx_unix_ns`.
pub fn header_attachment(frame: &CameraFrameMsg, rx_unix_ns: u64) -> Result<Vec<u8>, String> {
    let mut v = serde_json::to_value(frame).map_err(|e| e.to_string())?;
    let obj = v
        .as_object_mut()
        .ok_or_else(|| "the header is not a JSON object".to_string())?;
    obj.insert("bridge_rx_unix_ns".into(), rx_unix_ns.into());
    serde_json::to_vec(&v).map_err(|e| e.to_string())
}

/// The camera's frames to Zenoh as JPEG.
pub(crate) struct CameraOut {
    sub: Subscriber<Transport, CameraFrameMsg, ()>,
    publisher: Publisher<'static>,
    limiter: RateLimiter,
    quality: u8,
    counters: Counters,
    warned_rx: bool,
    warned_tx: bool,
    warned_frame: bool,
}

impl CameraOut {
    /// Opens the camera's subscriber and the JPEG publisher.
    pub fn open(
        node: &IpcNode,
        ns: &str,
        robot: &str,
        session: &Session,
        max_rate_hz: f64,
        quality: u8,
    ) -> Result<Self, BridgeError> {
        Ok(Self {
            sub: CAMERA_FRAME.subscriber(node, ns, robot)?,
            publisher: declare_publisher(session, robot, CAMERA_FRAME.name, Encoding::IMAGE_JPEG)?,
            limiter: RateLimiter::new(max_rate_hz),
            quality,
            counters: Counters::default(),
            warned_rx: false,
            warned_tx: false,
            warned_frame: false,
        })
    }
}

impl OutPort for CameraOut {
    fn name(&self) -> &'static str {
        CAMERA_FRAME.name
    }

    fn poll(&mut self, now_ns: u64, gate: GateState) -> bool {
        let d = drain(&self.sub, CAMERA_FRAME.name, &mut self.warned_rx);
        let Some((frame, rx)) = d.newest else {
            return false;
        };
        // Not a link sample: the gate decides (the frame stays in shared memory for this).
        let open = gate.passes(&*frame);
        if !admit(&mut self.counters, &mut self.limiter, d.n, now_ns, open) {
            return true;
        }
        // Compressed straight from shared memory: the 57 600 bytes are never copied.
        let mut jpeg = Vec::new();
        let encoded = encode_jpeg(&frame, self.quality, &mut jpeg)
            .and_then(|()| header_attachment(&frame, rx));
        drop(frame);
        match encoded {
            Ok(header) => put(
                &self.publisher,
                jpeg,
                header,
                &mut self.counters,
                CAMERA_FRAME.name,
                &mut self.warned_tx,
            ),
            Err(reason) => {
                self.counters.refused += 1;
                if !std::mem::replace(&mut self.warned_frame, true) {
                    log::warn!("camera_frame: frame refused: {reason}");
                }
            }
        }
        true
    }

    fn counters(&self) -> Counters {
        self.counters
    }
}
