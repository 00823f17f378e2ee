//! `onboard`: the robot-computer command. Lock-step missions against `sim_hal`, the same in real
//! time with the world in its own process, loop timing, record replay, and the real hardware.
//!
//! Exit status: 0 success, 1 mission failed (or replay not identical), 2 bad input (a config
//! file, a record, a missing driver).

mod child;
mod cmd_doa_eval;
mod cmd_formation;
mod cmd_formation_carry;
mod cmd_hil;
mod cmd_rcamp;
mod cmd_replay;
mod cmd_run;
mod cmd_sim;
mod cmd_timing;
mod cmd_wmg;
mod error;
mod paths;
mod report;
mod signals;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use controller::alloc_count::CountingAllocator;

/// Every allocation is counted per thread, so cycles can prove they allocate nothing.
#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

#[derive(Parser)]
#[command(
    name = "onboard",
    version,
    about = "Onboard software of the collaborative rescue robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a mission in lock-step against the simulated world (deterministic, faster than real time).
    Sim {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print one JSON object with the mission's figures as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Write a binary record of every cycle's inputs and outputs to this file.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
        /// Draw the world, the plans and the driven path into this SVG file.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Folder for the pictures and RSS logs of RCAMP missions (default `runs/<mission>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Run a mission in real time with the world in its own process (hardware in the loop).
    Hil {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print one JSON object with the mission's figures as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Write a binary record of every cycle's inputs and outputs to this file.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
    },
    /// Run the real-time loop with the UGV task set against sim_hal and report its timing.
    Timing {
        /// Loop rate, Hz.
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// How long, s.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// The mission whose world and robot to use.
        #[arg(long, default_value = "config/missions/demo.toml")]
        mission: PathBuf,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// Replay a record through the same tasks and check every output is bit-identical.
    Replay {
        /// The record file.
        record: PathBuf,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// Run on the real hardware backends named by a robot file.
    Run {
        /// The robot file (TOML).
        robot: PathBuf,
    },
    /// Formation obstacle avoidance (CBP-RRT, annex A).
    #[command(subcommand)]
    Formation(FormationCommand),
    /// Fit a wireless map (GRF, annex B) to a logged RSS trace and predict mean and variance.
    Wmg {
        /// The log: CSV with columns t,x,y,rss_dbm (and optionally bssid).
        #[arg(long, value_name = "LOG.csv")]
        log: PathBuf,
        /// Points to predict at: CSV with columns x,y (default: a grid over the log's extent).
        #[arg(long, value_name = "POINTS.csv")]
        predict: Option<PathBuf>,
        /// Use these hyperparameters as they are, without optimisation.
        #[arg(
            long,
            value_name = "C,SIGMA_C,SIGMA_W,SIGMA_N",
            allow_hyphen_values = true
        )]
        hyper: Option<String>,
        /// Output: CSV with columns x,y,mean,var.
        #[arg(long, value_name = "OUT.csv")]
        out: PathBuf,
        /// Also draw the mean and variance maps.
        #[arg(long, value_name = "MAP.png")]
        png: Option<PathBuf>,
    },
    /// The planner process (started by `sim`, `hil` and `timing`).
    #[command(hide = true)]
    Planner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The radio planner process of an RCAMP mission (started by `sim`).
    #[command(hide = true)]
    RadioPlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
        /// `rcamp` (communication-aware) or `shortest` (the baseline).
        #[arg(long, value_parser = parse_radio_kind, default_value = "rcamp")]
        kind: planners::radio_service::RadioPlannerKind,
        /// Write the RSS log and the final radio map into this folder on exit.
        #[arg(long, value_name = "DIR")]
        dump: Option<PathBuf>,
    },
    /// The formation planner process of a formation_carry mission (started by `sim`).
    #[command(hide = true)]
    FormationPlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The world process of a hardware-in-the-loop run (started by `hil`).
    #[command(hide = true)]
    World {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
}

#[derive(Subcommand)]
enum FormationCommand {
    /// Plan a formation motion on a world file.
    Plan {
        /// The world (JSON: obstacles, start, goal, formation, clearance).
        #[arg(long, value_name = "WORLD.json")]
        world: PathBuf,
        /// `cbp` (CBP-RRT) or `li` (LI-RRT, the baseline).
        #[arg(long, value_parser = parse_method, default_value = "cbp")]
        method: formation::Method,
        /// `rrt`, `birrt` or `rrtstar` (remark 3.1).
        #[arg(long, value_parser = parse_variant, default_value = "rrt")]
        variant: formation::Variant,
        /// Random seed of the tree.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Draw the world, the tree and formation snapshots into this SVG file.
        #[arg(long, value_name = "OUT.svg")]
        svg: Option<PathBuf>,
    },
    /// The variants of remark 3.1 (RRT, BiRRT, RRT*) for both methods on the same random worlds.
    Variants {
        /// Obstacle counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "50,150,250")]
        obstacles: Vec<usize>,
        /// Runs per obstacle count.
        #[arg(long, default_value_t = 20)]
        runs: usize,
        /// Print one JSON object (`{"rows": [...]}`) as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// The Table I experiment: both methods on the same random worlds.
    Bench {
        /// Obstacle counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "0,25,50,100,150,200,250")]
        obstacles: Vec<usize>,
        /// Runs per obstacle count.
        #[arg(long, default_value_t = 100)]
        runs: usize,
        /// Where RRT samples the formation's centre: the obstacle square grown by this much, m
        /// (annex A does not say; default: the formation's reach, so the start is inside).
        #[arg(long, value_name = "M")]
        sample_margin: Option<f64>,
        /// Print one JSON object (`{"rows": [...]}`) as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
}

fn parse_radio_kind(s: &str) -> Result<planners::radio_service::RadioPlannerKind, String> {
    match s {
        "rcamp" => Ok(planners::radio_service::RadioPlannerKind::Rcamp),
        "shortest" => Ok(planners::radio_service::RadioPlannerKind::ShortestPath),
        _ => Err(format!(
            "unknown radio planner {s:?}: use rcamp or shortest"
        )),
    }
}

fn parse_method(s: &str) -> Result<formation::Method, String> {
    match s {
        "cbp" => Ok(formation::Method::Cbp),
        "li" => Ok(formation::Method::Li),
        _ => Err(format!("unknown method {s:?}: use cbp or li")),
    }
}

fn parse_variant(s: &str) -> Result<formation::Variant, String> {
    match s {
        "rrt" => Ok(formation::Variant::Rrt),
        "birrt" => Ok(formation::Variant::BiRrt),
        "rrtstar" => Ok(formation::Variant::RrtStar),
        _ => Err(format!("unknown variant {s:?}: use rrt, birrt or rrtstar")),
    }
}

fn main() -> ExitCode {
    // The formation planner's few lines per plan (shortcut, timing, result) are worth seeing;
    // the A* and radio planners log a line per request, too many for the default.
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or(
            "warn,onboard=info,controller=info,planners::formation_service=info",
        ),
    )
    .format_timestamp_millis()
    .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim {
            mission,
            json,
            record,
            svg,
            out,
        } => match cmd_rcamp::is_rcamp(&mission) {
            Ok(true) => cmd_rcamp::run(&mission, json, out.as_deref()),
            Ok(false) => cmd_sim::run(&mission, json, record.as_deref(), svg.as_deref()),
            Err(e) => Err(e),
        },
        Command::Hil {
            mission,
            json,
            record,
        } => cmd_hil::run(&mission, json, record.as_deref()),
        Command::Timing {
            rate,
            seconds,
            mission,
            json,
        } => cmd_timing::run(rate, seconds, &mission, json),
        Command::Replay { record, json } => cmd_replay::run(&record, json),
        Command::Run { robot } => cmd_run::run(&robot),
        Command::Formation(FormationCommand::Plan {
            world,
            method,
            variant,
            seed,
            json,
            svg,
        }) => cmd_formation::plan(&world, method, variant, seed, json, svg.as_deref()),
        Command::Formation(FormationCommand::Variants {
            obstacles,
            runs,
            json,
        }) => cmd_formation::variants(&obstacles, runs, json),
        Command::Formation(FormationCommand::Bench {
            obstacles,
            runs,
            sample_margin,
            json,
        }) => cmd_formation::bench(&obstacles, runs, sample_margin, json),
        Command::Wmg {
            log,
            predict,
            hyper,
            out,
            png,
        } => cmd_wmg::run(cmd_wmg::WmgOptions {
            log,
            predict,
            hyper,
            out,
            png,
        }),
        Command::Planner { mission, ns } => {
            child::planner_main(&mission, &ns, planners::mains::astar_planner)
        }
        Command::RadioPlanner {
            mission,
            ns,
            kind,
            dump,
        } => child::planner_main(&mission, &ns, |p| {
            planners::mains::radio_planner(p, kind, dump.as_deref())
        }),
        Command::FormationPlanner { mission, ns } => {
            child::planner_main(&mission, &ns, planners::mains::formation_planner)
        }
        Command::World { mission, ns } => child::world_main(&mission, &ns),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn command_line_is_well_formed() {
        Cli::command().debug_assert();
    }
}
