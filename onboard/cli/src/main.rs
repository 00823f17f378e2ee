//! `onboard`: the robot-computer command. Argument handling only: every command is a function of
//! the `missions` library (lock-step missions against `sim_hal`, the same in real time with the
//! world in its own process, loop timing, record replay, the real hardware, the offline tools)
//! or of the `planners` library (the planner processes a mission starts), or of the `bridge`
//! library (the Zenoh bridge to the operator station).
//!
//! Exit status: 0 success, 1 the mission or check failed, 2 bad input (a file, a key, an option
//! that cannot be honoured, a record that does not read).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use missions::MissionError;
use runtime::alloc_count::CountingAllocator;

/// Every allocation is counted per thread, so cycles can prove they allocate nothing.
#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

/// Exit codes, as every command's `--help` states them.
const EXIT_CODES: &str = "Exit status: 0 success, 1 failed (the mission or check did not succeed), \
                          2 bad input (a file, a key or an option that cannot be honoured).";

#[derive(Parser)]
#[command(
    name = "onboard",
    version,
    about = "Onboard software of the collaborative rescue robots",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a mission in lock-step against the simulated world (deterministic, faster than real time).
    #[command(after_help = EXIT_CODES)]
    Sim {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print one JSON object with the mission's figures as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Write a record of every cycle of every run to this file (`onboard replay` reads it).
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
        /// Draw the world, the plans and the driven paths into this file (.svg or .png).
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Folder for the pictures (and RSS logs) of rcamp, xview and registration missions
        /// (default `runs/<mission>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Run a mission in real time with the world in its own process (hardware in the loop).
    #[command(after_help = EXIT_CODES)]
    Hil {
        /// The mission file (TOML).
        mission: PathBuf,
        /// Print one JSON object with the mission's figures as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Write a record of every cycle to this file.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
    },
    /// Run the real-time loop of a mission's robot against sim_hal and report its timing.
    #[command(after_help = EXIT_CODES)]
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
        /// Run the loop thread under SCHED_FIFO with mlockall and the PM QoS latency request
        /// (each refused with a warning where the OS says no).
        #[arg(long)]
        realtime: bool,
        /// Pin the loop thread to this CPU.
        #[arg(long, value_name = "N")]
        cpu: Option<usize>,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// Replay a record through the same tasks and check every output is bit-identical.
    #[command(after_help = EXIT_CODES)]
    Replay {
        /// The record file.
        record: PathBuf,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// The web operator station (annex C): the robot's camera inside the DoA colour bar, free
    /// look and tank control from the keyboard or a gamepad, over Zenoh to the bridge. Prints the
    /// page's URL with its token; runs until SIGINT or SIGTERM.
    #[command(after_help = EXIT_CODES)]
    Station {
        /// Zenoh endpoint of the bridge.
        #[arg(long, value_name = "ENDPOINT", default_value = "tcp/127.0.0.1:7447")]
        connect: String,
        /// The robot's name in the keys `tradr/{robot}/...`.
        #[arg(long, default_value = "ugv1")]
        robot: String,
        /// HTTP address of the page (default 127.0.0.1:8080; port 0 picks a free one). An
        /// address other than loopback puts the robot's controls on the network: given only
        /// explicitly, with a warning.
        #[arg(long, value_name = "ADDR:PORT")]
        listen: Option<std::net::SocketAddr>,
        /// Most commands per second sent to the robot (the page sends at this rate).
        #[arg(long, value_name = "HZ", default_value_t = 20.0)]
        command_rate_hz: f64,
        /// Silence from the robot after which the link counts as lost (SIGNAL LOST), ms.
        #[arg(long, value_name = "MS", default_value_t = 1000)]
        signal_timeout_ms: u64,
        /// At SIGINT or SIGTERM, print the station's figures as one JSON line.
        #[arg(long)]
        json: bool,
    },
    /// Run on the real hardware backends named by a robot file (a UGV on its CANopen tracks; a
    /// MAV on its autopilot, EPM board and camera, flying one pick of a `mav_pick` mission).
    #[command(after_help = EXIT_CODES)]
    Run {
        /// The robot file (TOML).
        robot: PathBuf,
        /// A mission file. A UGV: its goals for the plan client and its map for the planner
        /// process. A MAV (required): its `[mav_pick]` section and its first goal, the drop zone.
        #[arg(long, value_name = "MISSION.toml")]
        mission: Option<PathBuf>,
        /// iceoryx2 namespace (default `onboard`).
        #[arg(long)]
        ns: Option<String>,
        /// Stop after this long, s (default: until SIGINT or SIGTERM).
        #[arg(long)]
        seconds: Option<f64>,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// Formation obstacle avoidance (CBP-RRT, annex A).
    #[command(subcommand, after_help = EXIT_CODES)]
    Formation(FormationCommand),
    /// Communication-aware motion planning (RCAMP, annex B).
    #[command(subcommand, after_help = EXIT_CODES)]
    Rcamp(RcampCommand),
    /// Fit a wireless map (GRF, annex B) to a logged RSS trace and predict mean and variance.
    #[command(after_help = EXIT_CODES)]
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
        /// Keep no two samples closer than this, m (0: every row of the log).
        #[arg(long, value_name = "M", default_value_t = 0.5)]
        min_spacing: f64,
        /// Keep at most this many samples per layer, widening the spacing (0: no cap; the fit
        /// is O(n³) in the samples kept).
        #[arg(long, value_name = "N", default_value_t = 500)]
        max_samples: usize,
        /// Print one JSON object (layers, rows, samples kept, hyperparameters) as the last line
        /// of stdout.
        #[arg(long)]
        json: bool,
    },
    /// Register a UGV map into a UAV map (annex F): prints the transform, inliers, fitness,
    /// RMSE and per-stage times.
    #[command(after_help = EXIT_CODES)]
    Register {
        /// The UGV's map, mapped into the target (PLY).
        #[arg(long, value_name = "UGV.ply")]
        source: PathBuf,
        /// The UAV's map (PLY).
        #[arg(long, value_name = "UAV.ply")]
        target: PathBuf,
        /// A realization of annex F table I: fpfh, fpfh-gr, fpfh-fgr, fpfh-fgr-gr, shot,
        /// shot-gr, shot-fgr, shot-fgr-gr, fpfh-seg, shot-seg, esf-seg; or ours, footprint
        /// (vertical surfaces' footprints voted over yaw and translation, for gravity-aligned
        /// maps).
        #[arg(long, value_parser = parse_registration_method, default_value = "shot")]
        method: registration::Method,
        /// Estimate with FGR instead of RANSAC.
        #[arg(long)]
        fgr: bool,
        /// Remove the ground plane before extracting features.
        #[arg(long)]
        ground_removal: bool,
        /// Print one JSON object (transform, inliers, fitness, rmse_m, time_ms) as the last
        /// line of stdout.
        #[arg(long)]
        json: bool,
        /// Seed of the random choices (RANSAC, FGR, ground fitting).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// The Zenoh bridge to the operator station: the bridge file's services out of and into
    /// iceoryx2 namespace NS, until SIGINT or SIGTERM.
    #[command(after_help = EXIT_CODES)]
    Bridge {
        /// The bridge file (TOML), e.g. config/bridge/ugv_teleop.toml.
        file: PathBuf,
        /// iceoryx2 namespace of the controller whose services to bridge.
        #[arg(long)]
        ns: String,
        /// The robot's name, over the file's `robot` (one file for every robot of a team).
        #[arg(long)]
        robot: Option<String>,
        /// Zenoh endpoint to connect to (repeatable), over the file's `zenoh.connect`.
        #[arg(long)]
        connect: Vec<String>,
        /// Print one JSON object with the per-service counts as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// The A* planner process (started by `sim`, `hil` and `timing`).
    #[command(hide = true, after_help = EXIT_CODES)]
    Planner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The radio planner process of an RCAMP mission (started by `sim`).
    #[command(hide = true, after_help = EXIT_CODES)]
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
        /// Plan on this radio map (x,y,mean,var) instead of the learned one: the layout
        /// benchmark's oracle, given the simulator's true mean field.
        #[arg(long, value_name = "MAP.csv")]
        oracle_map: Option<PathBuf>,
    },
    /// One robot of a formation_carry_distributed mission: its controller in a process of its
    /// own, on the team's mission clock (started by `sim`, the team's coordinator).
    #[command(hide = true, after_help = EXIT_CODES)]
    FormationMember {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of this robot.
        #[arg(long)]
        ns: String,
        /// Its slot in formation.offsets.
        #[arg(long)]
        member: usize,
        /// Unix time of mission time 0, ns (the same for every robot).
        #[arg(long)]
        epoch_unix_ns: u64,
        /// Where to write its ground truth when stopped.
        #[arg(long)]
        report: PathBuf,
    },
    /// The formation planner process of a formation_carry mission (started by `sim`).
    #[command(hide = true, after_help = EXIT_CODES)]
    FormationPlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The X-View planner process of an xview mission (started by `sim` when the mission's
    /// `[xview] planner = "process"`): answers query graphs against the last database graph.
    #[command(hide = true, after_help = EXIT_CODES)]
    XviewPlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The exploration planner process of an explore mission (started by `sim` when the
    /// mission's `[explore] planner_process = true`).
    #[command(hide = true, after_help = EXIT_CODES)]
    ExplorePlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
        /// Write each region query's iso-surface as `DIR/iso_q<seq>.ply`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The iso-surface's grid cell, m (with --out).
        #[arg(long, default_value_t = 0.01, requires = "out")]
        cell: f64,
    },
    /// The β-field planner process of a deform mission (started by `sim` when the mission's
    /// `[deform] planner_process = true`).
    #[command(hide = true, after_help = EXIT_CODES)]
    DeformPlanner {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
    /// The simulated CAN bus and track drives of a robot file in real time, bridged over
    /// iceoryx2 for `onboard run` with `devices.canopen.transport = "hil"`, until SIGTERM.
    #[command(hide = true)]
    CanWorld {
        /// The robot file.
        robot: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
        /// Print one JSON object with the drives' end state as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
    /// The world process of a hardware-in-the-loop run (started by `hil`).
    #[command(hide = true, after_help = EXIT_CODES)]
    World {
        /// The mission file.
        mission: PathBuf,
        /// iceoryx2 namespace of the run.
        #[arg(long)]
        ns: String,
    },
}

#[derive(Subcommand)]
enum RcampCommand {
    /// RCAMP, the shortest-path baseline and an oracle (RCAMP on the simulator's true mean
    /// field) on random sites, each after the same short exploration loop.
    #[command(after_help = EXIT_CODES)]
    Bench {
        /// How many random layouts.
        #[arg(long, default_value_t = 40)]
        layouts: usize,
        /// Layout i is drawn from seed SEED + i.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The robot file the layouts' missions name.
        #[arg(
            long,
            value_name = "ROBOT.toml",
            default_value = "config/robots/ugv.toml"
        )]
        robot: PathBuf,
        /// Folder for the layouts' missions, logs and the picture (default `runs/rcamp_bench`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// RCAMP's radio map mean: `path_loss` (extrapolates) or `constant` (annex B eq. 6).
        #[arg(long, value_parser = parse_map_mean, default_value = "path_loss")]
        map_mean: settings::rcamp::MapMean,
    },
}

#[derive(Subcommand)]
enum FormationCommand {
    /// Plan a formation motion on a world file.
    #[command(after_help = EXIT_CODES)]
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
        /// Wall-time budget of the search, s: it stops unsuccessful when spent.
        #[arg(long, value_name = "S", default_value_t = 60.0)]
        time_limit: f64,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
        /// Draw the world, the tree and formation snapshots into this file (.svg or .png).
        #[arg(long, value_name = "OUT.svg")]
        svg: Option<PathBuf>,
    },
    /// The variants of remark 3.1 (RRT, BiRRT, RRT*) for both methods on the same random worlds.
    #[command(after_help = EXIT_CODES)]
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
    #[command(after_help = EXIT_CODES)]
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
    use planners::radio_service::RadioPlannerKind;
    match s {
        "rcamp" => Ok(RadioPlannerKind::Rcamp),
        "shortest" => Ok(RadioPlannerKind::ShortestPath),
        _ => Err(format!(
            "unknown radio planner {s:?}: use rcamp or shortest"
        )),
    }
}

fn parse_map_mean(s: &str) -> Result<settings::rcamp::MapMean, String> {
    match s {
        "path_loss" => Ok(settings::rcamp::MapMean::PathLoss),
        "constant" => Ok(settings::rcamp::MapMean::Constant),
        _ => Err(format!("unknown map mean {s:?}: use path_loss or constant")),
    }
}

fn parse_method(s: &str) -> Result<formation::Method, String> {
    match s {
        "cbp" => Ok(formation::Method::Cbp),
        "li" => Ok(formation::Method::Li),
        _ => Err(format!("unknown method {s:?}: use cbp or li")),
    }
}

fn parse_registration_method(s: &str) -> Result<registration::Method, String> {
    s.parse()
}

fn parse_variant(s: &str) -> Result<formation::Variant, String> {
    match s {
        "rrt" => Ok(formation::Variant::Rrt),
        "birrt" => Ok(formation::Variant::BiRrt),
        "rrtstar" => Ok(formation::Variant::RrtStar),
        _ => Err(format!("unknown variant {s:?}: use rrt, birrt or rrtstar")),
    }
}

/// Runs a command that ends with success or failure.
fn outcome(r: Result<bool, MissionError>) -> Result<ExitCode, MissionError> {
    r.map(|ok| {
        if ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        }
    })
}

fn run(command: Command) -> Result<ExitCode, MissionError> {
    use missions::tools;
    match command {
        Command::Sim {
            mission,
            json,
            record,
            svg,
            out,
        } => outcome(missions::run_sim::run(
            &mission,
            &missions::run_sim::SimOptions {
                json,
                record,
                svg,
                out,
            },
        )),
        Command::Hil {
            mission,
            json,
            record,
        } => outcome(missions::hil::run(&mission, json, record.as_deref())),
        Command::Timing {
            rate,
            seconds,
            mission,
            realtime,
            cpu,
            json,
        } => outcome(missions::timing::run(&missions::timing::TimingOptions {
            rate_hz: rate,
            seconds,
            mission,
            realtime,
            cpu,
            json,
        })),
        Command::Replay { record, json } => outcome(missions::replay::run(&record, json)),
        Command::Run {
            robot,
            mission,
            ns,
            seconds,
            json,
        } => outcome(missions::real::run(
            &robot,
            &missions::real::RunOptions {
                mission,
                ns,
                seconds,
                json,
            },
        )),
        Command::CanWorld { robot, ns, json } => {
            outcome(missions::can_world::run(&robot, &ns, json))
        }
        Command::Formation(FormationCommand::Plan {
            world,
            method,
            variant,
            seed,
            time_limit,
            json,
            svg,
        }) => outcome(tools::formation::plan(
            &world,
            &tools::formation::PlanOptions {
                method,
                variant,
                seed,
                time_limit_s: time_limit,
            },
            json,
            svg.as_deref(),
        )),
        Command::Formation(FormationCommand::Variants {
            obstacles,
            runs,
            json,
        }) => outcome(tools::formation::variants(&obstacles, runs, json)),
        Command::Formation(FormationCommand::Bench {
            obstacles,
            runs,
            sample_margin,
            json,
        }) => outcome(tools::formation::bench(
            &obstacles,
            runs,
            sample_margin,
            json,
        )),
        Command::Wmg {
            log,
            predict,
            hyper,
            out,
            png,
            min_spacing,
            max_samples,
            json,
        } => outcome(tools::wmg::run(tools::wmg::WmgOptions {
            min_spacing_m: min_spacing,
            max_samples,
            json,
            log,
            predict,
            hyper,
            out,
            png,
        })),
        Command::Rcamp(RcampCommand::Bench {
            layouts,
            seed,
            robot,
            out,
            json,
            map_mean,
        }) => outcome(missions::kinds::rcamp::bench::run(
            &missions::kinds::rcamp::bench::BenchOptions {
                layouts,
                seed,
                robot,
                out: out.unwrap_or_else(|| PathBuf::from("runs/rcamp_bench")),
                json,
                map_mean,
            },
        )),
        Command::Register {
            source,
            target,
            method,
            fgr,
            ground_removal,
            json,
            seed,
        } => Ok(registration::command::main(
            &registration::command::RegisterArgs {
                source,
                target,
                method,
                fgr,
                ground_removal,
                json,
                seed,
            },
        )),
        Command::Planner { mission, ns } => {
            outcome(missions::children::planner_main(&mission, &ns, |a| {
                planners::mains::astar_planner(a)
            }))
        }
        Command::RadioPlanner {
            mission,
            ns,
            kind,
            dump,
            oracle_map,
        } => outcome(missions::children::planner_main(&mission, &ns, |a| {
            planners::mains::radio_planner(a, kind, dump.as_deref(), oracle_map.as_deref())
        })),
        Command::FormationMember {
            mission,
            ns,
            member,
            epoch_unix_ns,
            report,
        } => {
            missions::children::watch_parent();
            missions::kinds::formation_distributed::member::main(
                &missions::kinds::formation_distributed::member::MemberArgs {
                    mission,
                    namespace: ns,
                    member,
                    epoch_unix_ns,
                    report,
                },
            )
            .map(|()| ExitCode::SUCCESS)
        }
        Command::FormationPlanner { mission, ns } => {
            outcome(missions::children::planner_main(&mission, &ns, |a| {
                planners::mains::formation_planner(a)
            }))
        }
        Command::XviewPlanner { mission, ns } => {
            outcome(missions::children::planner_main(&mission, &ns, |a| {
                planners::mains::xview_planner(a)
            }))
        }
        Command::ExplorePlanner {
            mission,
            ns,
            out,
            cell,
        } => outcome(missions::children::planner_main(&mission, &ns, |a| {
            let meshes = out.map(|dir| planners::explore_service::MeshOutput { dir, cell_m: cell });
            planners::mains::explore_planner(a, meshes)
        })),
        Command::DeformPlanner { mission, ns } => {
            outcome(missions::children::planner_main(&mission, &ns, |a| {
                planners::mains::deform_planner(a)
            }))
        }
        Command::Bridge {
            file,
            ns,
            robot,
            connect,
            json,
        } => {
            missions::signals::install();
            let iceoryx2_config = missions::paths::iceoryx2_config(&file);
            Ok(bridge::command::main(&bridge::command::BridgeArgs {
                file: &file,
                namespace: &ns,
                iceoryx2_config: iceoryx2_config.as_deref(),
                json,
                stop: missions::signals::stop_flag(),
                overrides: &bridge::config::Overrides { robot, connect },
            }))
        }
        Command::Station {
            connect,
            robot,
            listen,
            command_rate_hz,
            signal_timeout_ms,
            json,
        } => {
            let mut config = station::StationConfig::new(connect);
            config.robot = robot;
            config.command_rate_hz = command_rate_hz;
            config.signal_timeout = std::time::Duration::from_millis(signal_timeout_ms);
            if let Some(listen) = listen {
                if !listen.ip().is_loopback() {
                    eprintln!(
                        "warning: station: listening on {listen}, not loopback: anyone who \
                         reaches it and has the token drives the robot"
                    );
                }
                config.listen = listen;
            }
            station::run(config, json)
                .map(|_| ExitCode::SUCCESS)
                .map_err(|e| match e {
                    station::StationError::Usage(_) | station::StationError::Listen { .. } => {
                        MissionError::Usage(e.to_string())
                    }
                    _ => MissionError::Runtime(e.to_string()),
                })
        }
        Command::World { mission, ns } => outcome(missions::hil::world_main(&mission, &ns)),
    }
}

fn main() -> ExitCode {
    let logger = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(
        "warn,onboard=info,missions=info,runtime=info,tasks=info,planners::formation_service=info,bridge=info,station=info",
    ))
    .format_timestamp_millis()
    .build();
    // In front of env_logger: the control loop's thread queues its records instead of
    // formatting them on the heap (`runtime::rt_log`).
    let max_level = logger.filter();
    if let Err(e) = runtime::rt_log::install(Box::new(logger), max_level) {
        eprintln!("warning: {e}");
    }
    ipc::quiet_iceoryx2_log();
    let code = match run(Cli::parse().command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    };
    runtime::rt_log::flush();
    code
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
