//! The figures of one RCAMP run, accumulated cycle by cycle from ground truth and the
//! controller's outputs (outside the measured cycle).

use runtime::stats::LoopStats;
use serde::Serialize;

/// Figures of one run's autonomous phase.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    /// Share of the autonomous phase's time with the link up (ground truth link state).
    pub connected_fraction: f64,
    /// Lowest RSS the link adapter read in the autonomous phase, dBm (null if none).
    pub min_rss_dbm: Option<f64>,
    /// Distance driven in the autonomous phase, m (ground truth).
    pub path_length_m: f64,
    /// Every goal reached.
    pub reached_goal: bool,
    /// Mission time of the autonomous phase until the goal (or the time limit), s.
    pub time_s: f64,
    /// From the first loss of the link (in the survey's last moment or later) to its return:
    /// distance driven, m.
    pub reconnect_distance_m: Option<f64>,
    /// The same in time, s.
    pub reconnect_time_s: Option<f64>,
    /// Times the link was lost in the autonomous phase (or ended the survey).
    pub link_losses: u32,
    /// Time with the link down in the autonomous phase, s (ground truth).
    pub disconnected_s: f64,
    /// Every loss of the link over the whole run, each with its return (none: not back by the
    /// end of the run).
    pub outages: Vec<LinkOutage>,
    /// Every change of the link's AP over the whole run (ground truth): mission time, s, and the
    /// AP (1-based, as the mission lists them) or null when the link is lost.
    pub link_changes: Vec<(f64, Option<usize>)>,
    /// Collisions over the whole run (ground truth).
    pub collisions: u64,
    /// Smallest clearance over the whole run, m.
    pub min_clearance_m: f64,
    /// Plans received over the whole run.
    pub plans_received: u64,
    /// Every path received (status OK) and the objective it was planned with.
    pub plans: Vec<PlanNote>,
    /// Most allocations in one control cycle over the whole run.
    pub alloc_per_cycle_max: u64,
    /// Control cycles over the whole run.
    pub cycles: u64,
    /// The survey phase.
    pub survey: SurveyFigures,
    /// The RSS log the radio planner trained on (`onboard wmg --log` format).
    pub rss_log: String,
}

/// Figures of the survey phase.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SurveyFigures {
    /// Mission time spent, s.
    pub time_s: f64,
    /// Share of it with the link up.
    pub connected_fraction: f64,
    /// Survey waypoints reached.
    pub waypoints_reached: u32,
    /// Whether teleoperation ended because the link was lost.
    pub ended_by_link_loss: bool,
    /// Where the robot was when the survey ended (TP when the link was lost), m (ground truth).
    pub end_m: Option<[f64; 2]>,
    /// Time with the link down, s (ground truth).
    pub disconnected_s: f64,
}

/// A path the radio planner sent, and what it optimised.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PlanNote {
    /// Mission time it arrived, s.
    pub t_s: f64,
    /// The planner's plan number.
    pub plan_seq: u64,
    /// `shortest_path`, `rcamp_eq12`, `hierarchical`, `hierarchical_mean`, `survey` or
    /// `self_repair`.
    pub objective: &'static str,
    /// With `hierarchical`: the RSS floor kept, dBm (the mission's RSS_min, or lower where
    /// no path keeps it).
    pub rss_min_dbm: Option<f64>,
}

/// One loss of the link and its return.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LinkOutage {
    /// `survey` or `autonomous`: the phase the link was lost in.
    pub phase: &'static str,
    /// Mission time of the loss, s.
    pub lost_at_s: f64,
    /// Time until the link was back, s.
    pub reconnect_time_s: Option<f64>,
    /// Distance driven until then, m.
    pub reconnect_distance_m: Option<f64>,
    #[serde(skip)]
    lost_at_path_m: f64,
}

/// One cycle as the metrics see it.
#[derive(Debug, Clone, Copy)]
pub struct CycleView {
    /// Mission time, s.
    pub t_s: f64,
    /// True distance driven so far, m.
    pub path_m: f64,
    /// Ground-truth link state.
    pub connected: bool,
    /// The link adapter's RSS in this cycle's radio sample, dBm.
    pub link_rss_dbm: Option<f64>,
}

/// Running totals of one run.
#[derive(Debug, Default)]
pub struct RunMetrics {
    survey: SurveyFigures,
    survey_cycles: u64,
    survey_connected: u64,
    auto_cycles: u64,
    auto_connected: u64,
    auto_start: Option<(f64, f64)>,
    auto_end_s: Option<f64>,
    min_rss: Option<f64>,
    losses: u32,
    lost_at: Option<(f64, f64)>,
    reconnect: Option<(f64, f64)>,
    was_connected: bool,
    last_ap: Option<usize>,
    link_changes: Vec<(f64, Option<usize>)>,
    outages: Vec<LinkOutage>,
    plans: Vec<PlanNote>,
    /// The outage not yet over.
    open_outage: Option<usize>,
    last_t_s: Option<f64>,
    auto_disconnected_s: f64,
    plans_received: u64,
    alloc_max: u64,
    cycles: u64,
    reached_goal: bool,
}

impl RunMetrics {
    /// Notes the AP the link is with; returns true when it changed.
    pub fn link_ap(&mut self, t_s: f64, ap: Option<usize>) -> bool {
        let changed = ap != self.last_ap;
        if changed {
            self.last_ap = ap;
            self.link_changes.push((t_s, ap.map(|i| i + 1)));
        }
        changed
    }

    /// Counts a plan received and notes what it optimised.
    pub fn plan_received(&mut self, t_s: f64, p: &ipc::Plan) {
        self.plans_received += 1;
        if p.status == ipc::plan_status::OK {
            self.plans.push(PlanNote {
                t_s,
                plan_seq: p.plan_seq,
                objective: ipc::plan_objective::name(p.objective),
                rss_min_dbm: matches!(
                    p.objective,
                    ipc::plan_objective::HIERARCHICAL | ipc::plan_objective::HIERARCHICAL_MEAN
                )
                .then_some(f64::from(p.rss_min_dbm)),
            });
        }
    }

    /// Every outage and its return, and the time with the link down, for either phase; returns
    /// how long this cycle was down, s.
    fn observe_link(&mut self, c: CycleView, phase: &'static str) -> f64 {
        let dt = self.last_t_s.map_or(0.0, |t| (c.t_s - t).max(0.0));
        self.last_t_s = Some(c.t_s);
        if self.was_connected && !c.connected && self.open_outage.is_none() {
            self.open_outage = Some(self.outages.len());
            self.outages.push(LinkOutage {
                phase,
                lost_at_s: c.t_s,
                reconnect_time_s: None,
                reconnect_distance_m: None,
                lost_at_path_m: c.path_m,
            });
        }
        if c.connected
            && let Some(o) = self
                .open_outage
                .take()
                .and_then(|i| self.outages.get_mut(i))
        {
            o.reconnect_time_s = Some(c.t_s - o.lost_at_s);
            o.reconnect_distance_m = Some(c.path_m - o.lost_at_path_m);
        }
        if c.connected { 0.0 } else { dt }
    }

    /// A survey cycle; returns whether the link was lost in it.
    pub fn survey_cycle(&mut self, c: CycleView, waypoints_reached: u32) -> bool {
        self.survey_cycles += 1;
        self.survey_connected += u64::from(c.connected);
        self.survey.waypoints_reached = waypoints_reached;
        self.survey.disconnected_s += self.observe_link(c, "survey");
        let lost = self.was_connected && !c.connected;
        self.was_connected = c.connected;
        lost
    }

    /// The survey ends at `c` (`by_link_loss`: teleoperation lost its link).
    pub fn end_survey(&mut self, c: CycleView, at: [f64; 2], by_link_loss: bool) {
        self.survey.time_s = c.t_s;
        self.survey.end_m = Some(at);
        self.survey.ended_by_link_loss = by_link_loss;
        if by_link_loss {
            self.losses += 1;
            self.lost_at = Some((c.t_s, c.path_m));
        }
    }

    /// An autonomous cycle; `goal_reached` once every goal is.
    pub fn autonomous_cycle(&mut self, c: CycleView, goal_reached: bool) {
        self.auto_start.get_or_insert((c.t_s, c.path_m));
        self.auto_cycles += 1;
        self.auto_connected += u64::from(c.connected);
        if let Some(r) = c.link_rss_dbm {
            self.min_rss = Some(self.min_rss.map_or(r, |m| m.min(r)));
        }
        self.auto_disconnected_s += self.observe_link(c, "autonomous");
        if self.was_connected && !c.connected {
            self.losses += 1;
            self.lost_at.get_or_insert((c.t_s, c.path_m));
        }
        if !self.was_connected
            && c.connected
            && self.reconnect.is_none()
            && let Some((t0, d0)) = self.lost_at
        {
            self.reconnect = Some((c.t_s - t0, c.path_m - d0));
        }
        self.was_connected = c.connected;
        self.reached_goal |= goal_reached;
    }

    /// The autonomous phase ends at `t_s`.
    pub fn end_autonomous(&mut self, t_s: f64) {
        let s0 = self.auto_start.map_or(t_s, |a| a.0);
        self.auto_end_s = Some(t_s - s0);
    }

    /// Adds a finished loop's statistics.
    pub fn end_loop(&mut self, stats: &LoopStats) {
        self.alloc_max = self.alloc_max.max(stats.alloc_per_cycle_max);
        self.cycles += stats.cycles;
    }

    /// The figures, with the run's final ground truth.
    pub fn finish(mut self, truth: &sim_hal::Truth, rss_log: String) -> RunFigures {
        let ratio = |a: u64, n: u64| if n > 0 { a as f64 / n as f64 } else { 0.0 };
        self.survey.connected_fraction = ratio(self.survey_connected, self.survey_cycles);
        RunFigures {
            connected_fraction: ratio(self.auto_connected, self.auto_cycles),
            min_rss_dbm: self.min_rss,
            path_length_m: truth.path_length_m - self.auto_start.map_or(0.0, |a| a.1),
            reached_goal: self.reached_goal,
            time_s: self.auto_end_s.unwrap_or(0.0),
            reconnect_distance_m: self.reconnect.map(|r| r.1),
            reconnect_time_s: self.reconnect.map(|r| r.0),
            link_losses: self.losses,
            disconnected_s: self.auto_disconnected_s,
            outages: self.outages,
            link_changes: self.link_changes,
            collisions: truth.collisions,
            min_clearance_m: truth.min_clearance_m,
            plans_received: self.plans_received,
            plans: self.plans,
            alloc_per_cycle_max: self.alloc_max,
            cycles: self.cycles,
            survey: self.survey,
            rss_log,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t_s: f64, connected: bool) -> CycleView {
        CycleView {
            t_s,
            path_m: t_s,
            connected,
            link_rss_dbm: connected.then_some(-70.0 - t_s),
        }
    }

    #[test]
    fn a_loss_and_its_return_give_the_reconnection_figures() {
        let mut m = RunMetrics::default();
        for k in 0..10 {
            assert!(!m.survey_cycle(at(f64::from(k), true), 1));
        }
        m.end_survey(at(9.0, true), [0.0, 0.0], false);
        for k in 10..40 {
            let up = !(20..30).contains(&k);
            m.autonomous_cycle(at(f64::from(k), up), k == 39);
        }
        m.end_autonomous(39.0);
        let f = m.finish(&sim_hal::Truth::default(), String::new());
        assert_eq!(f.link_losses, 1);
        assert_eq!(f.reconnect_time_s, Some(10.0));
        assert_eq!(f.reconnect_distance_m, Some(10.0));
        assert!((f.connected_fraction - 20.0 / 30.0).abs() < 1e-12);
        assert_eq!(f.min_rss_dbm, Some(-109.0));
        assert!(f.reached_goal);
        assert_eq!(f.survey.connected_fraction, 1.0);
        assert_eq!(f.time_s, 29.0);
        assert_eq!(f.outages.len(), 1);
        assert_eq!(f.outages[0].lost_at_s, 20.0);
        assert_eq!(f.outages[0].reconnect_time_s, Some(10.0));
        assert!((f.disconnected_s - 10.0).abs() < 1e-12);
    }

    #[test]
    fn every_outage_is_reported_with_its_return_in_both_phases() {
        let mut m = RunMetrics::default();
        for k in 0..20 {
            // Down 5..8 s in the survey.
            m.survey_cycle(at(f64::from(k), !(5..8).contains(&k)), 1);
        }
        m.end_survey(at(19.0, true), [0.0, 0.0], false);
        for k in 20..60 {
            // Down 25..27 s, and from 50 s to the end.
            let up = !(25..27).contains(&k) && k < 50;
            m.autonomous_cycle(at(f64::from(k), up), false);
        }
        let f = m.finish(&sim_hal::Truth::default(), String::new());
        let o = &f.outages;
        assert_eq!(o.len(), 3, "{o:?}");
        assert_eq!(
            (o[0].phase, o[0].lost_at_s, o[0].reconnect_time_s),
            ("survey", 5.0, Some(3.0))
        );
        assert_eq!(
            (o[1].phase, o[1].reconnect_distance_m),
            ("autonomous", Some(2.0))
        );
        assert_eq!((o[2].lost_at_s, o[2].reconnect_time_s), (50.0, None));
        assert!((f.survey.disconnected_s - 3.0).abs() < 1e-12);
        assert!(
            (f.disconnected_s - 12.0).abs() < 1e-12,
            "{}",
            f.disconnected_s
        );
    }

    #[test]
    fn teleoperation_ending_on_link_loss_starts_the_reconnection_clock() {
        let mut m = RunMetrics::default();
        m.survey_cycle(at(0.0, true), 0);
        assert!(m.survey_cycle(at(1.0, false), 0));
        m.end_survey(at(1.0, false), [0.0, 0.0], true);
        m.autonomous_cycle(at(2.0, false), false);
        m.autonomous_cycle(at(5.0, true), false);
        let f = m.finish(&sim_hal::Truth::default(), String::new());
        assert_eq!(f.reconnect_time_s, Some(4.0));
        assert!(f.survey.ended_by_link_loss);
        assert!(!f.reached_goal);
    }
}
