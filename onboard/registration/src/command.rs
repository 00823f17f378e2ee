//! `onboard register`: two PLY files in, the transform and the figures out.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::error::Error;
use crate::method::Method;
use crate::pipeline::{RegistrationOptions, RegistrationResult, register};

/// The command's arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterArgs {
    /// The UGV's map (PLY).
    pub source: PathBuf,
    /// The UAV's map (PLY).
    pub target: PathBuf,
    /// The realization.
    pub method: Method,
    /// Use FGR instead of RANSAC.
    pub fgr: bool,
    /// Remove the ground plane first.
    pub ground_removal: bool,
    /// Print one JSON object as the last line of stdout.
    pub json: bool,
    /// Seed of the random choices.
    pub seed: u64,
}

/// Reads both clouds and registers them.
pub fn run(args: &RegisterArgs) -> Result<RegistrationResult, Error> {
    let method = args.method.with(args.fgr, args.ground_removal)?;
    let source = crate::ply::read(&args.source)?;
    let target = crate::ply::read(&args.target)?;
    let options = RegistrationOptions {
        method,
        seed: args.seed,
        ..RegistrationOptions::default()
    };
    register(&source, &target, &options)
}

/// Runs the command and prints its result: exit 0 with a transform, 1 if the clouds could not be
/// registered, 2 for bad input (a file or an option).
pub fn main(args: &RegisterArgs) -> ExitCode {
    match run(args) {
        Ok(r) => {
            if args.json {
                match serde_json::to_string(&r) {
                    Ok(line) => println!("{line}"),
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(1);
                    }
                }
            } else {
                println!("transform (source into target):");
                for row in &r.transform {
                    println!(
                        "  {:>10.5} {:>10.5} {:>10.5} {:>10.4}",
                        row[0], row[1], row[2], row[3]
                    );
                }
                println!(
                    "inliers {}  fitness {:.3}  rmse {:.3} m",
                    r.inliers, r.fitness, r.rmse_m
                );
                let t = &r.time_ms;
                println!(
                    "time ms: keypoints {:.1}  descriptors {:.1}  matching {:.1}  estimation {:.1}  refinement {:.1}  total {:.1}",
                    t.keypoints, t.descriptors, t.matching, t.estimation, t.refinement, t.total
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                Error::TooFewCorrespondences { .. } | Error::TooFewPoints { .. } => {
                    ExitCode::from(1)
                }
                _ => ExitCode::from(2),
            }
        }
    }
}
