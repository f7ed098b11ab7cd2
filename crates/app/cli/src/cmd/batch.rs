//! `fit2ear batch <dataset> --out DIR [--jobs N]`: every recording of a
//! dataset, in parallel, resumable; one failure never stops the others.

use crate::stdout::{out, outln};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `fit2ear batch`.
#[derive(clap::Args, Debug)]
pub struct BatchArgs {
    /// The dataset folder (a folder of recordings).
    pub dataset: PathBuf,
    /// Output folder: one result folder per recording, plus `summary.csv` and `summary.md`.
    #[arg(long)]
    pub out: PathBuf,
    /// Recordings reconstructed at once (default: 1; each already uses every core).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// A TOML file overriding any subset of the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Redo recordings that already have a result.
    #[arg(long)]
    pub force: bool,
}

struct Row {
    name: String,
    status: String,
    summary: Option<serde_json::Value>,
}

/// The number at `path` in a summary, if there is one.
fn number(s: &serde_json::Value, path: &[&str]) -> Option<f64> {
    path.iter().try_fold(s, |v, p| v.get(p))?.as_f64()
}

/// `number` scaled and formatted, empty when missing.
fn cell(s: &serde_json::Value, path: &[&str], scale: f64, decimals: usize) -> String {
    number(s, path)
        .map(|x| format!("{:.*}", decimals, x * scale))
        .unwrap_or_default()
}

fn one(rec: &Path, out: &Path, config: &f2e_pipeline::Config, force: bool) -> Row {
    let name = rec
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dest = out.join(&name);
    let summary_path = dest.join("summary.json");
    if !force
        && let Ok(text) = std::fs::read_to_string(&summary_path)
        && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
    {
        let status = match v.get("earplug_error").and_then(|e| e.as_str()) {
            Some(e) => format!("failed (cached): no earplug: {e}").replace(['\n', ','], " "),
            None => "ok (cached)".into(),
        };
        return Row {
            name,
            status,
            summary: Some(v),
        };
    }
    let progress = crate::progress::TerminalProgress::lines(&format!("[{name}] "));
    match f2e_pipeline::reconstruct(rec, &dest, config, &progress) {
        Ok(s) => {
            let status = match &s.earplug_error {
                // The rest of the outputs are written: keep their summary.
                Some(e) => {
                    let msg = format!("no earplug: {e}").replace(['\n', ','], " ");
                    eprintln!("[{name}] failed: {msg}");
                    format!("failed: {msg}")
                }
                None => "ok".into(),
            };
            Row {
                name,
                status,
                summary: serde_json::to_value(&s).ok(),
            }
        }
        Err(e) => {
            let msg = format!("{e:#}").replace(['\n', ','], " ");
            eprintln!("[{name}] failed: {msg}");
            Row {
                name,
                status: format!("failed: {msg}"),
                summary: None,
            }
        }
    }
}

/// Runs `fit2ear batch`.
pub fn run(args: BatchArgs) -> anyhow::Result<()> {
    let config = super::reconstruct::load_config(args.config.as_deref())?;
    let recordings = f2e_io::list_recordings(&args.dataset)?;
    anyhow::ensure!(
        !recordings.is_empty(),
        "{} holds no recordings",
        args.dataset.display()
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.max(1))
        .build()?;
    let rows: Vec<Row> = pool.install(|| {
        use rayon::prelude::*;
        recordings
            .par_iter()
            .map(|r| one(r, &args.out, &config, args.force))
            .collect()
    });
    let header = [
        "recording",
        "status",
        "frames",
        "seconds",
        "ate_mm",
        "chamfer_mm",
        "completeness_0.5mm",
        "earplug_mm3",
        "canal_mm",
        "min_wall_mm",
        "entrance_err_mm",
    ];
    let mut csv = header.join(",") + "\n";
    let mut md = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        " --- |".repeat(header.len())
    );
    let mut ok = 0;
    for r in &rows {
        let s = r.summary.clone().unwrap_or(serde_json::Value::Null);
        // The 0.5 mm entry of the completeness thresholds.
        let completeness = s
            .pointer("/eval/surface/thresholds")
            .and_then(|v| v.as_array())
            .and_then(|a| {
                a.iter().find(|t| {
                    t.get("threshold_m")
                        .and_then(|x| x.as_f64())
                        .is_some_and(|x| (x - 0.5e-3).abs() < 1e-9)
                })
            })
            .and_then(|t| t.get("completeness")?.as_f64())
            .map(|x| format!("{x:.3}"))
            .unwrap_or_default();
        let cells = [
            r.name.clone(),
            r.status.clone(),
            cell(&s, &["frames"], 1.0, 0),
            cell(&s, &["total_seconds"], 1.0, 1),
            cell(&s, &["eval", "trajectory", "ate_m", "rmse"], 1e3, 3),
            cell(&s, &["eval", "surface", "chamfer_m"], 1e3, 3),
            completeness,
            cell(&s, &["earplug", "volume_mm3"], 1.0, 0),
            cell(&s, &["earplug", "canal_length_mm"], 1.0, 1),
            cell(&s, &["earplug", "min_wall_thickness_mm"], 1.0, 2),
            cell(&s, &["eval", "anatomy", "entrance_error_m"], 1e3, 1),
        ];
        ok += usize::from(r.status.starts_with("ok"));
        csv += &(cells.join(",") + "\n");
        md += &format!("| {} |\n", cells.join(" | "));
    }
    f2e_io::write_atomic(&args.out.join("summary.csv"), csv.as_bytes())?;
    f2e_io::write_atomic(&args.out.join("summary.md"), md.as_bytes())?;
    out!("{md}");
    outln!(
        "{ok} of {} recordings reconstructed; tables in {}",
        rows.len(),
        args.out.display()
    );
    anyhow::ensure!(
        ok == rows.len(),
        "{} recordings failed (see the table)",
        rows.len() - ok
    );
    Ok(())
}
