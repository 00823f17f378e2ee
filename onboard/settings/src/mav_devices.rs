//! The MAV's devices besides its autopilot: the EPM gripper's pulse-driver board
//! (`devices.epm`) and the down camera (`devices.camera`). Each names its driver; only drivers
//! that exist parse, so a robot file that asks for another is refused at load.

use serde::{Deserialize, Serialize};

use crate::Validator;
use crate::mavlink::BAUDS;

/// How the EPM board is reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpmDriver {
    /// The board's UART through a serial port (`firmware/epm/PROTOCOL.md`).
    #[default]
    Serial,
}

/// `devices.epm` in the robot file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpmDevice {
    /// The driver. Default `serial`.
    #[serde(default)]
    pub driver: EpmDriver,
    /// The serial device node, for example `/dev/ttyUSB0`.
    pub port: String,
    /// The line's rate, baud. Default 115 200 (the board's).
    #[serde(default = "baud")]
    pub baud: u32,
}

fn baud() -> u32 {
    115_200
}

/// How the down camera is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraDriver {
    /// A Video4Linux2 capture device (UVC, CSI), YUYV or RGB3.
    #[default]
    V4l2,
}

/// `devices.camera` in the robot file; its size and calibration are `[camera]`'s.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDevice {
    /// The driver. Default `v4l2`.
    #[serde(default)]
    pub driver: CameraDriver,
    /// The device node, for example `/dev/video0`.
    pub device: String,
}

impl EpmDevice {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            "devices.epm.port",
            if self.port.is_empty() {
                Err("must name the serial device, for example /dev/ttyUSB0".into())
            } else {
                Ok(())
            },
        );
        v.check(
            "devices.epm.baud",
            if BAUDS.contains(&self.baud) {
                Ok(())
            } else {
                Err(format!("{} is not one of {BAUDS:?}", self.baud))
            },
        );
    }
}

impl CameraDevice {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            "devices.camera.device",
            if self.device.is_empty() {
                Err("must name the device node, for example /dev/video0".into())
            } else {
                Ok(())
            },
        );
    }
}
