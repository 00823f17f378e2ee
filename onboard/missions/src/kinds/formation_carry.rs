//! placeholder (being ported)
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;
use crate::run_sim::{PictureTarget, SimOptions};
/// placeholder
pub fn run(_: &MissionFiles, _: &SimOptions, _: Option<&PictureTarget>) -> Result<bool, MissionError> { Err(MissionError::Usage("porting".into())) }
