//! Offline tools beside the missions: the formation planner on a world file and its Table I
//! experiment (annex A), and the wireless map of a logged RSS trace (annex B).

pub mod formation;
pub mod wmg;
