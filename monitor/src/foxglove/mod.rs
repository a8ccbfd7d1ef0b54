//! What Foxglove shows of a run with no setup: per tick, the scene (agents, target, the
//! prescribed pattern placed at the tick's `s_o`, `alpha_o` and the agents' centroid) as a
//! well-known `foxglove.SceneUpdate`, the paths as another, and the invariants' current values
//! against their tolerances as a plottable JSON message. Pure: [`Views::tick`] turns what the
//! analysis derived from one tick into messages; the recorder writes them into
//! `recording.mcap` next to the raw channels (which replay reads; it ignores these), and
//! [`live`] serves the same messages over the Foxglove WebSocket protocol.
//!
//! The messages are JSON with the `jsonschema` encoding, which Foxglove reads for its
//! well-known schemas: the `foxglove` SDK crate writes its well-known messages as protobuf and
//! into an MCAP file of its own, while the recording is one `mcap::Writer` whose order replay
//! depends on; live, the SDK's server carries our JSON on raw channels, so a recorded and a
//! live message of a tick are the same bytes.

pub mod live;
pub mod scene;

use std::collections::BTreeMap;

use enclose_core::config::Config;
use enclose_core::contracts::report::{InvariantReport, InvariantStatus};
use enclose_core::{rotate, Vec2};
use schemars::JsonSchema;
use serde::Serialize;

use crate::tick::TickRecord;
use scene::{
    Color, KeyValuePair, LinePrimitive, LineType, Pose, SceneEntity, SceneUpdate, SpherePrimitive,
    TextPrimitive, Time, Vector3,
};

/// The scene of each tick: agents, target, placed pattern, centroid.
pub const SCENE_TOPIC: &str = "/enclose/scene";
/// The paths of the agents and the target, every [`Views::path_stride`] ticks.
pub const PATHS_TOPIC: &str = "/enclose/paths";
/// The invariants' current values, each tick.
pub const INVARIANTS_TOPIC: &str = "/enclose/invariants";
/// The one frame every entity is in: the world's.
pub const FRAME: &str = "world";

/// Most points a path keeps (and most path updates a run writes): the recording stays
/// linear in the run's length.
const PATH_POINTS: u64 = 128;

const AGENT: Color = Color {
    r: 0.2,
    g: 0.5,
    b: 1.0,
    a: 1.0,
};
const TARGET: Color = Color {
    r: 1.0,
    g: 0.25,
    b: 0.2,
    a: 1.0,
};
const PATTERN: Color = Color {
    r: 0.2,
    g: 0.85,
    b: 0.3,
    a: 0.6,
};
const CENTROID: Color = Color {
    r: 1.0,
    g: 0.85,
    b: 0.1,
    a: 1.0,
};
/// A robot the team excluded (failover): grey, half transparent.
const EXCLUDED: Color = Color {
    r: 0.55,
    g: 0.55,
    b: 0.55,
    a: 0.7,
};
const TEXT: Color = Color {
    r: 1.0,
    g: 1.0,
    b: 1.0,
    a: 1.0,
};

/// One invariant's values at a tick, for plotting.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct CheckValues {
    /// The newest value (`null` if not finite).
    pub current: Option<f64>,
    /// What it must stay within (at most, for errors; at least, for distances).
    pub tolerance: Option<f64>,
    /// The smallest margin so far (tolerance minus error; distance minus bound).
    pub min_margin: Option<f64>,
    /// 1 holds, 0 unknown, -1 violated: plottable.
    pub status: i8,
}

/// `/enclose/invariants`: the tick's fit and costs and every invariant's values, keyed by
/// invariant name with `-` written `_` (so `/enclose/invariants.checks.scale.current` is a
/// Foxglove message path).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct InvariantsFrame {
    /// Tick.
    pub tick: u64,
    /// Run time, s.
    pub t: f64,
    /// `s_o` of the truth (eq. 11).
    pub s_o: Option<f64>,
    /// `alpha_o` of the truth (eq. 9), rad.
    pub alpha_o: Option<f64>,
    /// gamma (eq. 14).
    pub gamma: Option<f64>,
    /// gamma_minus (eq. 15).
    pub gamma_minus: Option<f64>,
    /// Distance from the agents' centroid to the target.
    pub centroid_distance: Option<f64>,
    /// Every invariant of the run.
    pub checks: BTreeMap<String, CheckValues>,
}

/// The messages of one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TickViews {
    /// On [`SCENE_TOPIC`].
    pub scene: SceneUpdate,
    /// On [`PATHS_TOPIC`], every few ticks and at the last.
    pub paths: Option<SceneUpdate>,
    /// On [`INVARIANTS_TOPIC`].
    pub invariants: InvariantsFrame,
}

/// Builds the Foxglove views of a run, tick by tick; keeps the paths.
#[derive(Debug, Clone)]
pub struct Views {
    pattern: Vec<Vec2>,
    radius: f64,
    target_radius: f64,
    path_stride: u64,
    agent_paths: Vec<Vec<Vector3>>,
    target_path: Vec<Vector3>,
    /// Unicycles: how far ahead of its axle centre each robot's controlled point is.
    offset: Option<f64>,
}

impl Views {
    /// The views of a run of `config`.
    pub fn new(config: &Config) -> Self {
        let pattern = config.pattern.offsets().to_vec();
        // A visible size: the safety radius, or a fraction of the pattern's size.
        let size = pattern.iter().map(|c| c.norm()).fold(0.0, f64::max);
        let fallback = (0.04 * size).max(1e-3);
        let or = |r: f64| {
            if r.is_finite() && r > 0.0 {
                r
            } else {
                fallback
            }
        };
        Self {
            radius: or(config.safety.agent_radius),
            target_radius: or(config.safety.target_radius),
            path_stride: config.clock.steps.div_ceil(PATH_POINTS).max(1),
            agent_paths: vec![Vec::new(); pattern.len()],
            target_path: Vec::new(),
            offset: config.model.unicycle().map(|u| u.offset),
            pattern,
        }
    }

    /// Every how many ticks the paths take a point and are written.
    pub fn path_stride(&self) -> u64 {
        self.path_stride
    }

    /// The messages of the tick `record` (the last of the run if `last`), with the run's
    /// invariants as they stand after it; after an agreed exclusion, the survivors' team.
    pub fn tick(
        &mut self,
        record: &TickRecord,
        last: bool,
        invariants: &[InvariantReport],
        survivors: Option<Survivors<'_>>,
    ) -> TickViews {
        let time = Time::from_secs(record.t);
        let paths = (record.tick % self.path_stride == 0 || last).then(|| {
            for (path, q) in self.agent_paths.iter_mut().zip(&record.agents) {
                path.push(Vector3::planar(*q));
            }
            self.target_path.push(Vector3::planar(record.target));
            self.paths(time)
        });
        TickViews {
            scene: self.scene(record, time, survivors),
            paths,
            invariants: frame(record, invariants),
        }
    }

    /// The pattern placed at the fit: `centroid + s_o R(alpha_o) c_i` (none if degenerate).
    pub fn placed_pattern(&self, record: &TickRecord) -> Option<Vec<Vec2>> {
        placed(&self.pattern, record)
    }

    fn scene(&self, record: &TickRecord, time: Time, team: Option<Survivors<'_>>) -> SceneUpdate {
        let excluded = team.map_or(&[][..], |t| t.excluded);
        let mut agents = SceneEntity::new("agents".into(), FRAME, time);
        for (k, q) in record.agents.iter().enumerate() {
            let out = excluded.contains(&k);
            agents
                .spheres
                .push(sphere(*q, self.radius, if out { EXCLUDED } else { AGENT }));
            agents.texts.push(TextPrimitive {
                pose: Pose::at(Vector3::planar(*q)),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: TEXT,
                text: if out {
                    format!("{k} (excluded)")
                } else {
                    k.to_string()
                },
            });
        }
        if let Some(bodies) = self.bodies(record) {
            agents.lines.push(bodies);
        }
        agents.metadata.push(KeyValuePair {
            key: "tick".into(),
            value: record.tick.to_string(),
        });
        let mut target = SceneEntity::new("target".into(), FRAME, time);
        target
            .spheres
            .push(sphere(record.target, self.target_radius, TARGET));
        let mut pattern = SceneEntity::new("pattern".into(), FRAME, time);
        // After an exclusion, the survivors' pattern placed at their own fit.
        let (fitted, placed) = match team {
            Some(t) => (t.record, placed(t.pattern, t.record)),
            None => (record, self.placed_pattern(record)),
        };
        if let Some(placed) = placed {
            for p in &placed {
                pattern.spheres.push(sphere(*p, self.radius, PATTERN));
            }
            pattern.lines.push(line(
                LineType::LineLoop,
                placed.iter().map(|p| Vector3::planar(*p)).collect(),
                PATTERN,
            ));
            let centroid = fitted.agents.iter().sum::<Vec2>() / fitted.agents.len() as f64;
            pattern
                .spheres
                .push(sphere(centroid, 0.5 * self.radius, CENTROID));
        }
        for (key, value) in [("s_o", fitted.s_o), ("alpha_o", fitted.alpha_o)] {
            pattern.metadata.push(KeyValuePair {
                key: key.into(),
                value: value.to_string(),
            });
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![agents, target, pattern],
        }
    }

    /// Unicycles: each robot's body, a segment from its axle centre to the controlled point
    /// `offset` ahead of it (the agent's sphere), along its heading; none for single
    /// integrators, or when the state carries no heading for every agent.
    fn bodies(&self, record: &TickRecord) -> Option<LinePrimitive> {
        let offset = self.offset?;
        if record.headings.len() != record.agents.len() {
            return None;
        }
        let points = record
            .agents
            .iter()
            .zip(&record.headings)
            .flat_map(|(q, h)| {
                let axle = q - offset * Vec2::new(h.cos(), h.sin());
                [Vector3::planar(axle), Vector3::planar(*q)]
            })
            .collect();
        Some(line(LineType::LineList, points, AGENT))
    }

    fn paths(&self, time: Time) -> SceneUpdate {
        let mut paths = SceneEntity::new("paths".into(), FRAME, time);
        for path in &self.agent_paths {
            paths
                .lines
                .push(line(LineType::LineStrip, path.clone(), AGENT));
        }
        paths
            .lines
            .push(line(LineType::LineStrip, self.target_path.clone(), TARGET));
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![paths],
        }
    }
}

/// After an agreed exclusion (failover): who is out, and the survivors' newest tick and
/// pattern, to draw the failed robots apart and the survivors' own placed pattern.
#[derive(Debug, Clone, Copy)]
pub struct Survivors<'a> {
    /// The robots excluded, by id.
    pub excluded: &'a [usize],
    /// The survivors' newest tick (their positions, fit and costs).
    pub record: &'a TickRecord,
    /// Their pattern, indexed like `record.agents`.
    pub pattern: &'a [Vec2],
}

/// `pattern` placed at `record`'s fit: `centroid + s_o R(alpha_o) c_i` (none if degenerate).
fn placed(pattern: &[Vec2], record: &TickRecord) -> Option<Vec<Vec2>> {
    if !(record.s_o.is_finite() && record.alpha_o.is_finite()) || record.agents.is_empty() {
        return None;
    }
    let centroid = record.agents.iter().sum::<Vec2>() / record.agents.len() as f64;
    Some(
        pattern
            .iter()
            .map(|c| centroid + record.s_o * rotate(*c, record.alpha_o))
            .collect(),
    )
}

fn sphere(at: Vec2, radius: f64, color: Color) -> SpherePrimitive {
    let d = 2.0 * radius;
    SpherePrimitive {
        pose: Pose::at(Vector3::planar(at)),
        size: Vector3 { x: d, y: d, z: d },
        color,
    }
}

fn line(line_type: LineType, points: Vec<Vector3>, color: Color) -> LinePrimitive {
    LinePrimitive {
        line_type,
        pose: Pose::origin(),
        thickness: 2.0,
        scale_invariant: true,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn frame(record: &TickRecord, invariants: &[InvariantReport]) -> InvariantsFrame {
    let checks = invariants
        .iter()
        .map(|i| {
            let status = match i.status {
                InvariantStatus::Holds => 1,
                InvariantStatus::Unknown => 0,
                InvariantStatus::Violated => -1,
            };
            let values = CheckValues {
                current: finite(i.current),
                tolerance: finite(i.tolerance),
                min_margin: finite(i.min_margin),
                status,
            };
            (i.name.replace('-', "_"), values)
        })
        .collect();
    InvariantsFrame {
        tick: record.tick,
        t: record.t,
        s_o: finite(record.s_o),
        alpha_o: finite(record.alpha_o),
        gamma: finite(record.gamma),
        gamma_minus: finite(record.gamma_minus),
        centroid_distance: finite(record.centroid_distance),
        checks,
    }
}

#[cfg(test)]
mod tests;
