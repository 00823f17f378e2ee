//! `onboard wmg`: the offline wireless map tool (annex B WMG on a logged RSS trace).

use std::path::PathBuf;

use pictures::{HeatGrid, NamedPath, RadioMapPicture, palette};
use radio::tool::{WmgArgs, parse_hyper, run_wmg};

use crate::error::MissionError;

/// The tool's options, as given on the command line.
pub struct WmgOptions {
    /// `t,x,y,rss_dbm[,bssid]` log.
    pub log: PathBuf,
    /// `x,y` points to predict at.
    pub predict: Option<PathBuf>,
    /// `C,SIGMA_C,SIGMA_W,SIGMA_N`, used as given.
    pub hyper: Option<String>,
    /// `x,y,mean,var` output.
    pub out: PathBuf,
    /// Picture of the map.
    pub png: Option<PathBuf>,
}

/// Fits the map and writes the predictions.
pub fn run(o: WmgOptions) -> Result<bool, MissionError> {
    let mut args = WmgArgs::new(o.log, o.out);
    args.predict = o.predict;
    args.want_map = o.png.is_some();
    if let Some(h) = &o.hyper {
        args.hyper = Some(parse_hyper(h).map_err(|e| MissionError::Usage(e.to_string()))?);
    }
    // A picture that cannot be written is found before the fit, not after it.
    let png = crate::run_sim::PictureTarget::open(o.png.as_deref())?;
    let report = run_wmg(&args).map_err(|e| MissionError::Usage(e.to_string()))?;
    for l in &report.layers {
        let h = l.grf.hyper();
        let merged = if l.grf.len() < l.rows {
            format!(
                " (thinning merged {} rows closer than {} m to a kept one, or beyond {} samples)",
                l.rows - l.grf.len(),
                args.fit.min_spacing_m,
                args.fit.max_samples
            )
        } else {
            String::new()
        };
        eprintln!(
            "layer {:?}: {} rows, {} samples kept{merged}, C = {:.2} dBm, sigma_c = {:.2} dB, sigma_w = {:.2} m, sigma_n = {:.2} dB, \
             log marginal likelihood {:.2}{}",
            l.bssid,
            l.rows,
            l.grf.len(),
            h.mean_dbm,
            h.sigma_c_db,
            h.sigma_w_m,
            h.sigma_n_db,
            l.lml,
            if l.given_hyper {
                " (hyperparameters as given)"
            } else {
                " (optimised)"
            }
        );
    }
    eprintln!(
        "{} predictions written to {}",
        report.points_written,
        args.out.display()
    );
    if let (Some(png), Some(map)) = (&png, &report.map) {
        let g = map.grid();
        let mut picture = RadioMapPicture::new(
            format!("WMG radio map of {}", args.log.display()),
            HeatGrid::new(g.origin_m, g.resolution_m, g.nx, g.ny),
            map.mean().to_vec(),
            map.var().to_vec(),
        );
        let log = NamedPath::solid("logged drive", report.log_points.clone(), palette(0));
        picture.paths.push(log);
        png.write(&picture)?;
    }
    Ok(true)
}
