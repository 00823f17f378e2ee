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
    /// Smallest spacing of the samples kept, m (0: every row).
    pub min_spacing_m: f64,
    /// Most samples kept per layer (0: no cap).
    pub max_samples: usize,
    /// Print the JSON line.
    pub json: bool,
}

/// Fits the map and writes the predictions.
pub fn run(o: WmgOptions) -> Result<bool, MissionError> {
    let mut args = WmgArgs::new(o.log, o.out);
    args.predict = o.predict;
    args.want_map = o.png.is_some();
    if !(o.min_spacing_m.is_finite() && o.min_spacing_m >= 0.0) {
        return Err(MissionError::Usage(format!(
            "--min-spacing: must be a finite number >= 0, got {}",
            o.min_spacing_m
        )));
    }
    args.fit.min_spacing_m = o.min_spacing_m;
    args.fit.max_samples = o.max_samples;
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
                " (thinning left out {} rows: closer than {} m to a kept one, or beyond {} \
                 samples; --min-spacing 0 --max-samples 0 keeps every row)",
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
    if o.json {
        let layers: Vec<_> = report
            .layers
            .iter()
            .map(|l| {
                let h = l.grf.hyper();
                serde_json::json!({
                    "bssid": l.bssid, "rows": l.rows, "samples_kept": l.grf.len(),
                    "mean_dbm": h.mean_dbm, "sigma_c_db": h.sigma_c_db,
                    "sigma_w_m": h.sigma_w_m, "sigma_n_db": h.sigma_n_db,
                    "log_marginal_likelihood": l.lml, "hyper_given": l.given_hyper,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "layers": layers,
                "min_spacing_m": args.fit.min_spacing_m,
                "max_samples": args.fit.max_samples,
                "points_written": report.points_written,
            })
        );
    }
    Ok(true)
}
