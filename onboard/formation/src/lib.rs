//! Formation obstacle avoidance with RRT and constraint-based programming (CBP-RRT) and the
//! linear-interpolation baseline (LI-RRT), after annex A of the reference (Båberg and Ögren).
//!
//! - [`cbp`]: one QP per 0.2 s step (annex A problem 2.4, eqs. 11-19) and a 5 s run of it.
//! - [`rrt`]: algorithm 1 with SELECT_INPUT by linear interpolation or CBP; RRT, BiRRT, RRT*.
//! - [`world`]: obstacle worlds from JSON files or random as in annex A §IV.
//! - [`smoothing`]: shortcuts, rounded corners and smoothing of a planned path.
//! - [`timing`]: the speed profile that times a path for the slots' bounds.
//! - [`bench`](mod@bench): the Table I experiment and the reference's numbers.
#![warn(missing_docs)]

pub mod bench;
pub mod cbp;
pub mod geom;
pub mod grid;
pub mod kdtree;
pub mod rrt;
pub mod scene;
pub mod smoothing;
pub mod state;
pub mod timing;
pub mod world;

pub use cbp::{CbpConfig, CbpWorkspace, SpeedLimits, cbp_step, run_cbp};
pub use geom::{Point, Pose};
pub use rrt::{Method, PlanConfig, PlanResult, Variant, plan};
pub use scene::Scene;
pub use state::State;
pub use world::{Obstacle, World, WorldError, random_world};
