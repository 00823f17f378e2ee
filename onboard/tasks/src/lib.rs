//! The task kinds of every robot, dispatched statically through [`AnyTask`].
//!
//! - [`arm`]: the arm's touch (guard, free motion, hybrid force/position control);
//! - [`ugv`]: UGV navigation (state estimation, plan client, path following, safety, the robot
//!   state);
//! - [`radio`]: WiFi samples and the direction of arrival (annex C);
//! - [`mav`]: aerial picking (the picking paper's fig. 4): the down camera's detector endpoint and
//!   the pick task;
//! - [`formation`]: formation carrying (annex A): setpoints, guard, one slot tracker per robot,
//!   goal; and the trajectory thread's setpoint feed.
//!
//! Every step is allocation-free, non-blocking and panic-free (the no-alloc tests prove it with
//! the counting allocator, faults included). Each kind configures itself from its section of the
//! robot file's task graph and names the key of a wrong value.
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod arm;
mod check;
pub mod formation;
pub mod mav;
pub mod radio;
pub mod ugv;

runtime::task_set! {
    /// Every task kind of the product.
    pub enum AnyTask {
        StateEstimator(ugv::StateEstimator),
        PlanClient(ugv::PlanClient),
        PathFollower(ugv::PathFollower),
        UgvSafety(ugv::UgvSafety),
        UgvState(ugv::RobotStateReport),
        Teleop(ugv::Teleop),
        Radio(radio::RadioTask),
        FormationSetpoints(formation::setpoints::FormationSetpoints),
        FormationGuard(formation::guard::FormationGuard),
        SlotTracker(formation::tracker::SlotTracker),
        FormationGoal(formation::goal::FormationGoal),
        FormationMemberState(formation::member::FormationMemberReport),
        ArmGuard(arm::guard::ArmGuard),
        ArmTouch(arm::touch::ArmTouch),
        MavPick(mav::pick::MavPick),
    }
}
