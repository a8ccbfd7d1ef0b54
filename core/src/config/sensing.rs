//! `[sensing]`: the agents' frames and scales, the noise, the run's seed.

use serde::Deserialize;

use super::{invalid, Config, ConfigError};
use crate::law::Precondition;
use crate::sensing::{FrameSpec, ScaleSpec};
use crate::visibility::Visibility;

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum ListOrName {
    Name(String),
    List(Vec<f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSensing {
    #[serde(default = "aligned")]
    frames: ListOrName,
    #[serde(default = "unit")]
    scales: ListOrName,
    #[serde(default)]
    noise_std: f64,
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_scale_range")]
    scale_range: [f64; 2],
    #[serde(default = "default_scale_wobble")]
    scale_wobble: f64,
    #[serde(default = "default_scale_omega")]
    scale_omega: f64,
    #[serde(default)]
    range: Option<f64>,
    #[serde(default)]
    k_nearest: Option<usize>,
    #[serde(default)]
    fov_deg: Option<f64>,
}

fn aligned() -> ListOrName {
    ListOrName::Name("aligned".into())
}
fn unit() -> ListOrName {
    ListOrName::Name("unit".into())
}
fn default_scale_range() -> [f64; 2] {
    [0.5, 2.0]
}
fn default_scale_wobble() -> f64 {
    0.3
}
fn default_scale_omega() -> f64 {
    0.5
}

impl Default for RawSensing {
    fn default() -> Self {
        Self {
            frames: aligned(),
            scales: unit(),
            noise_std: 0.0,
            seed: 0,
            scale_range: default_scale_range(),
            scale_wobble: default_scale_wobble(),
            scale_omega: default_scale_omega(),
            range: None,
            k_nearest: None,
            fov_deg: None,
        }
    }
}

/// Sensing model settings, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensing {
    /// Frame rotations.
    pub frames: FrameSpec,
    /// Measurement scales.
    pub scales: ScaleSpec,
    /// Standard deviation of the Gaussian noise on each coordinate of each measurement.
    pub noise_std: f64,
    /// Seed of every random choice of the run (frames, scales, noise, random-walk target).
    pub seed: u64,
    /// Who sees whom (full by default).
    pub visibility: Visibility,
}

/// Validate `[sensing]` for `n` agents.
pub(super) fn validate_sensing(s: RawSensing, n: usize) -> Result<Sensing, ConfigError> {
    let frames = match s.frames {
        ListOrName::Name(name) => match name.as_str() {
            "aligned" => FrameSpec::Aligned,
            "random" => FrameSpec::Random,
            other => return Err(invalid("sensing.frames", format!("`{other}` is not a frame spec: use \"aligned\", \"random\" or a list of {n} angles in rad"))),
        },
        ListOrName::List(v) => {
            if v.len() != n {
                return Err(invalid("sensing.frames", format!("has {} angles but there are {n} agents", v.len())));
            }
            if v.iter().any(|a| !a.is_finite()) {
                return Err(invalid("sensing.frames", "must be finite angles in rad"));
            }
            FrameSpec::Given(v)
        }
    };
    let scales = match s.scales {
        ListOrName::Name(name) => match name.as_str() {
            "unit" => ScaleSpec::Unit,
            "unknown" => {
                let [lo, hi] = s.scale_range;
                if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
                    return Err(invalid("sensing.scale_range", format!("[{lo}, {hi}] must satisfy 0 < low <= high")));
                }
                if !(s.scale_wobble.is_finite() && (0.0..1.0).contains(&s.scale_wobble)) {
                    return Err(invalid("sensing.scale_wobble", format!("must be in [0, 1), got {}", s.scale_wobble)));
                }
                if !(s.scale_omega.is_finite() && s.scale_omega >= 0.0) {
                    return Err(invalid("sensing.scale_omega", format!("must be >= 0, got {}", s.scale_omega)));
                }
                ScaleSpec::Unknown { range: s.scale_range, wobble: s.scale_wobble, omega: s.scale_omega }
            }
            other => return Err(invalid("sensing.scales", format!("`{other}` is not a scale spec: use \"unit\", \"unknown\" or a list of {n} positive scales"))),
        },
        ListOrName::List(v) => {
            if v.len() != n {
                return Err(invalid("sensing.scales", format!("has {} scales but there are {n} agents", v.len())));
            }
            if v.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
                return Err(invalid("sensing.scales", "must be finite numbers > 0"));
            }
            ScaleSpec::Given(v)
        }
    };
    if !(s.noise_std.is_finite() && s.noise_std >= 0.0) {
        return Err(invalid(
            "sensing.noise_std",
            format!("must be >= 0, got {}", s.noise_std),
        ));
    }
    Ok(Sensing {
        frames,
        scales,
        noise_std: s.noise_std,
        seed: s.seed,
        visibility: validate_visibility(s.range, s.k_nearest, s.fov_deg)?,
    })
}

/// `sensing.range`, `sensing.k_nearest` and `sensing.fov_deg`.
fn validate_visibility(
    range: Option<f64>,
    k_nearest: Option<usize>,
    fov_deg: Option<f64>,
) -> Result<Visibility, ConfigError> {
    if let Some(r) = range.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(invalid(
            "sensing.range",
            format!("must be a distance > 0 in metres, got {r}; leave it out to see everyone"),
        ));
    }
    if let Some(f) = fov_deg.filter(|f| !(f.is_finite() && *f > 0.0 && *f <= 360.0)) {
        return Err(invalid(
            "sensing.fov_deg",
            format!("must be in (0, 360] degrees, got {f}; leave it out to see all around"),
        ));
    }
    Ok(Visibility {
        range,
        k_nearest,
        fov_rad: fov_deg.map(f64::to_radians),
    })
}

/// What a partial view cannot go with: failover predicts every teammate's step, the agreed
/// pair of `swarm.normalise` and the steering term of `swarm.steer` need agents that may be
/// out of view.
pub(super) fn refuse_with_a_partial_view(config: &Config) -> Result<(), ConfigError> {
    if config.sensing.visibility.is_full() {
        return Ok(());
    }
    let why = "needs every agent in view, and `sensing.range`, `k_nearest` or `fov_deg` hide some: remove one or the other";
    let conflict = if config.failover.is_some() {
        Some("swarm.failover")
    } else if config.normalise.is_some() {
        Some("swarm.normalise")
    } else if config.steer.is_some() {
        Some("swarm.steer")
    } else {
        None
    };
    match conflict {
        Some(key) => Err(invalid(key, why)),
        None => Ok(()),
    }
}

/// The paper's results assume every agent sees every other one (section 3): a partial view
/// is outside them, whatever the law.
pub(super) fn partial_view_precondition(v: &Visibility) -> Option<Precondition> {
    if v.is_full() {
        return None;
    }
    let mut limits = Vec::new();
    if let Some(r) = v.range {
        limits.push(format!("range {r} m"));
    }
    if let Some(f) = v.fov_rad {
        limits.push(format!("field of view {:.0} deg", f.to_degrees()));
    }
    if let Some(k) = v.k_nearest {
        limits.push(format!("the {k} nearest"));
    }
    Some(Precondition {
        name: "full-visibility",
        holds: false,
        reason: format!(
            "each agent sees only some teammates ({}): Lemma 5.1, 5.2 and Theorem 5.4 assume every agent sees every other one (section 3), so they are measured, not claimed",
            limits.join(", ")
        ),
    })
}
