//! The one configuration of the whole pipeline: every stage's config nested,
//! each with its documented defaults (defined only in that stage's `Default`).
//! A TOML file may override any subset; unknown keys are an error.

use crate::error::PipelineError;

/// What is read from the recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReadConfig {
    /// Depth beyond this is invalid, metres. Ear scans are taken at 0.2–0.4 m.
    pub max_depth_m: f32,
    /// Rectify each frame's depth and colour with the lens distortion
    /// `meta.json` gives (Apple's lookup tables), so that the pinhole
    /// intrinsics hold. Default true; without a distortion in `meta.json`
    /// frames are read as captured either way.
    pub rectify: bool,
}

impl Default for ReadConfig {
    fn default() -> Self {
        Self {
            max_depth_m: 1.5,
            rectify: true,
        }
    }
}

/// Which outputs besides the ear model and earplug are written.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputConfig {
    /// Also build the two-part casting mould (`mould_a.stl`, `mould_b.stl`, `mould.3mf`).
    /// Default false.
    pub mould: bool,
    /// Measure the outputs against `groundtruth/` when the recording has one
    /// (ATE/RPE, surface metrics, earplug fit; about 2 s). Default true.
    pub evaluate: bool,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            mould: false,
            evaluate: true,
        }
    }
}

/// Every stage's settings.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Reading the recording.
    pub read: ReadConfig,
    /// Clouds, registration, pose graph, calibration.
    pub trajectory: crate::trajectory::TrajectoryConfig,
    /// TSDF fusion of the depth frames.
    pub tsdf: f2e_surface::TsdfConfig,
    /// Isolating and cleaning the ear model.
    pub ear: f2e_surface::EarModelConfig,
    /// The earplug solid.
    pub earplug: f2e_earplug::EarplugConfig,
    /// The casting mould (used when `output.mould`).
    pub mould: f2e_earplug::MouldConfig,
    /// Optional outputs.
    pub output: OutputConfig,
}

impl Config {
    /// Reads a TOML file that overrides any subset of the defaults.
    pub fn from_toml_str(text: &str) -> Result<Self, PipelineError> {
        toml::from_str(text).map_err(|e| PipelineError::Config(e.to_string()))
    }

    /// The configuration as TOML (what `fit2ear config --default` prints and
    /// what `reconstruct` writes next to its outputs).
    pub fn to_toml_string(&self) -> Result<String, PipelineError> {
        toml::to_string_pretty(self).map_err(|e| PipelineError::Config(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let text = Config::default().to_toml_string().unwrap();
        let back = Config::from_toml_str(&text).unwrap();
        assert_eq!(back.to_toml_string().unwrap(), text);
    }

    #[test]
    fn partial_files_override_and_unknown_keys_fail() {
        let c = Config::from_toml_str("[read]\nmax_depth_m = 0.9\n").unwrap();
        assert_eq!(c.read.max_depth_m, 0.9);
        assert!(Config::from_toml_str("[read]\nmax_depth = 0.9\n").is_err());
        assert!(Config::from_toml_str("[nonsense]\n").is_err());
    }
}
