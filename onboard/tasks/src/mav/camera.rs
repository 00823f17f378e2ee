//! The down camera bound to slots (device kind [`DOWN_CAMERA`]: `sightings` out). Each cycle it
//! asks the camera for its newest frame, into a buffer allocated when it was bound; a new frame
//! goes through the §IV-C detector (`vision::detect::Detector`, its buffers also allocated at
//! bind) and its detections into the slot. An unchanged frame leaves the slot as it was; a
//! failed capture or a frame the detector refuses is counted and leaves it too, so the pick task
//! sees the frame number stop and treats it as sight lost.

use std::any::Any;

use hal::camera::Camera;
use hal::{Error, Nanos};
use runtime::hardware::{lifecycle, log_safe};
use runtime::{Context, Endpoint, EndpointError, GraphError, Io, Output, PortBinder};
use vision::detect::{Detection, Detector, MAX_DETECTIONS};

use super::{MAX_SIGHTINGS, Sighting, Sightings};

/// A down-facing camera with its detector: `sightings` out.
pub const DOWN_CAMERA: &str = "down_camera";

/// The endpoint.
pub struct DownCameraEndpoint<C> {
    name: String,
    camera: C,
    detector: Detector,
    frame: Vec<u8>,
    detections: heapless::Vec<Detection, MAX_DETECTIONS>,
    sightings: Output<Sightings>,
    last_sequence: Option<u32>,
    /// Captures that failed and frames the detector refused.
    pub bad_frames: u64,
}

impl<C: Camera + 'static> DownCameraEndpoint<C> {
    /// Binds `camera` with `detector`; `frame_len` is the largest frame it will deliver.
    pub fn bind(
        camera: C,
        detector: Detector,
        frame_len: usize,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            sightings: ports.output("sightings"),
            camera,
            detector,
            frame: vec![0; frame_len],
            detections: heapless::Vec::new(),
            last_sequence: None,
            bad_frames: 0,
        }))
    }

    /// The camera (fault injection outside the cycle).
    pub fn device_mut(&mut self) -> &mut C {
        &mut self.camera
    }
}

impl<C: Camera + 'static> Endpoint for DownCameraEndpoint<C> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.camera.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.camera.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.camera.capture_into(cx.now_ns, &mut self.frame);
        if !r.is_fresh() {
            if matches!(r.status, hal::Status::Failed(_)) {
                self.bad_frames += 1;
            }
            return;
        }
        let info = r.value;
        if self.last_sequence == Some(info.sequence) {
            return;
        }
        self.last_sequence = Some(info.sequence);
        let Some(frame) = self.frame.get(..info.len()) else {
            self.bad_frames += 1;
            return;
        };
        if self
            .detector
            .detect(frame, &info, &mut self.detections)
            .is_err()
        {
            self.bad_frames += 1;
            return;
        }
        let mut s = Sightings {
            frame: info.sequence,
            at_ns: r.stamp_ns,
            ..Sightings::default()
        };
        for (slot, d) in s.items.iter_mut().zip(self.detections.iter()) {
            *slot = Sighting {
                colour: d.colour,
                normalized: d.normalized,
                area_fraction: d.area_fraction,
            };
        }
        s.count = self.detections.len().min(MAX_SIGHTINGS) as u8;
        let _ = io.write(self.sightings, s);
    }

    fn write(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    fn safe_state(&mut self, now: Nanos) {
        if let Err(e) = self.camera.safe_state(now) {
            log::error!(
                "{}: could not enter its safe state: {}",
                self.name,
                e.kind()
            );
        }
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.camera.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
