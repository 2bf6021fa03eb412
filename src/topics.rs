//! Zenoh key expressions of every message, built only here: services never format a key
//! themselves.
//!
//! | key | message | schema |
//! | --- | --- | --- |
//! | `lifelong/<plant>/io` | [`IoSample`](crate::messages::IoSample) | `schemas/io.schema.json` |
//! | `lifelong/<plant>/truth` | [`Truth`](crate::messages::Truth) | `schemas/truth.schema.json` |
//! | `lifelong/<plant>/weights` | [`Weights`](crate::messages::Weights) | `schemas/weights.schema.json` |
//! | `lifelong/<plant>/weights/latest` | queryable answering [`Weights`](crate::messages::Weights) | same |
//! | `lifelong/<plant>/metrics` | [`Metrics`](crate::messages::Metrics) | `schemas/metrics.schema.json` |
//! | `lifelong/<plant>/command` | [`PlantCommand`](crate::messages::PlantCommand) | `schemas/command.schema.json` |
//! | `lifelong/<plant>/command/latest` | queryable answering [`PlantCommand`](crate::messages::PlantCommand) | same |
//! | `lifelong/<plant>/mpc/metrics` | [`ControllerMetrics`](crate::messages::ControllerMetrics) | `schemas/mpc-metrics.schema.json` |
//! | `lifelong/<plant>/sim/metrics` | [`LoopMetrics`](crate::messages::LoopMetrics) | `schemas/loop-metrics.schema.json` |
//! | `lifelong/<adapter>/fleet` | [`FleetStatus`](crate::messages::FleetStatus) of an adapter process | `schemas/fleet.schema.json` |
//! | `lifelong/<plant>/alive/<service>` | liveliness token of a service | none |

/// First chunk of every key.
pub const ROOT: &str = "lifelong";
/// The plant id when none is given.
pub const DEFAULT_PLANT: &str = "reactor2";

/// A plant id: one non-empty key chunk without Zenoh's special characters.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PlantId(String);

/// Why a plant id was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("plant id '{0}' is not valid: use letters, digits, '-', '_' and '.', not empty")]
pub struct InvalidPlantId(pub String);

impl PlantId {
    /// Checks a plant id.
    ///
    /// # Errors
    /// [`InvalidPlantId`] for an empty id or one with a character other than ASCII letters,
    /// digits, `-`, `_` and `.` (so no `/`, `*`, `$`, `?`, `#` or spaces).
    pub fn new(id: &str) -> Result<Self, InvalidPlantId> {
        let ok = !id.is_empty()
            && id.len() <= 64
            && id.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if ok {
            Ok(Self(id.to_string()))
        } else {
            Err(InvalidPlantId(id.to_string()))
        }
    }

    /// The id.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Default for PlantId {
    fn default() -> Self {
        Self(DEFAULT_PLANT.to_string())
    }
}

impl std::fmt::Display for PlantId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for PlantId {
    type Err = InvalidPlantId;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

/// The message streams of one plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// Plant samples.
    Io,
    /// The simulator's true parameters.
    Truth,
    /// Weight updates.
    Weights,
    /// The current weights, on query.
    WeightsLatest,
    /// Adapter health.
    Metrics,
    /// An adapter process's status over its whole fleet; the id is the adapter's name.
    Fleet,
    /// The whole model in force, on query.
    Model,
    /// The controller's commands.
    Command,
    /// The last command, on query.
    CommandLatest,
    /// Controller health.
    ControllerMetrics,
    /// The simulator's record of the commands, in closed loop.
    LoopMetrics,
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 11] = [
        Topic::Io,
        Topic::Truth,
        Topic::Weights,
        Topic::WeightsLatest,
        Topic::Metrics,
        Topic::Fleet,
        Topic::Model,
        Topic::Command,
        Topic::CommandLatest,
        Topic::ControllerMetrics,
        Topic::LoopMetrics,
    ];

    fn suffix(self) -> &'static str {
        match self {
            Topic::Io => "io",
            Topic::Truth => "truth",
            Topic::Weights => "weights",
            Topic::WeightsLatest => "weights/latest",
            Topic::Metrics => "metrics",
            Topic::Fleet => "fleet",
            Topic::Model => "model",
            Topic::Command => "command",
            Topic::CommandLatest => "command/latest",
            Topic::ControllerMetrics => "mpc/metrics",
            Topic::LoopMetrics => "sim/metrics",
        }
    }

    /// The key of this topic for `plant`.
    pub fn key(self, plant: &PlantId) -> String {
        format!("{ROOT}/{plant}/{}", self.suffix())
    }

    /// The JSON Schema of this topic's messages, as recorded on its MCAP channel; `schemas/`
    /// holds the same text under [`Topic::schema_file`].
    pub fn schema(self) -> schemars::Schema {
        use crate::messages;
        use schemars::schema_for;
        match self {
            Topic::Io => schema_for!(messages::IoSample),
            Topic::Truth => schema_for!(messages::Truth),
            Topic::Weights | Topic::WeightsLatest => schema_for!(messages::Weights),
            Topic::Metrics => schema_for!(messages::Metrics),
            Topic::Fleet => schema_for!(messages::FleetStatus),
            Topic::Model => schema_for!(messages::ModelInForce),
            Topic::Command | Topic::CommandLatest => schema_for!(messages::PlantCommand),
            Topic::ControllerMetrics => schema_for!(messages::ControllerMetrics),
            Topic::LoopMetrics => schema_for!(messages::LoopMetrics),
        }
    }

    /// The file under `schemas/` describing this topic's messages.
    pub fn schema_file(self) -> &'static str {
        match self {
            Topic::Io => "io.schema.json",
            Topic::Truth => "truth.schema.json",
            Topic::Weights | Topic::WeightsLatest => "weights.schema.json",
            Topic::Metrics => "metrics.schema.json",
            Topic::Fleet => "fleet.schema.json",
            Topic::Model => "model-in-force.schema.json",
            Topic::Command | Topic::CommandLatest => "command.schema.json",
            Topic::ControllerMetrics => "mpc-metrics.schema.json",
            Topic::LoopMetrics => "loop-metrics.schema.json",
        }
    }

    /// The schema's name as recorded (the message type).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Io => "lifelong.IoSample",
            Topic::Truth => "lifelong.Truth",
            Topic::Weights | Topic::WeightsLatest => "lifelong.Weights",
            Topic::Metrics => "lifelong.Metrics",
            Topic::Fleet => "lifelong.FleetStatus",
            Topic::Model => "lifelong.ModelInForce",
            Topic::Command | Topic::CommandLatest => "lifelong.PlantCommand",
            Topic::ControllerMetrics => "lifelong.ControllerMetrics",
            Topic::LoopMetrics => "lifelong.LoopMetrics",
        }
    }

    /// The plant and topic of a concrete key, if it is one of ours.
    pub fn parse(key: &str) -> Option<(PlantId, Topic)> {
        let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
        let (plant, suffix) = rest.split_once('/')?;
        let plant = PlantId::new(plant).ok()?;
        let topic = Topic::ALL.into_iter().find(|t| t.suffix() == suffix)?;
        Some((plant, topic))
    }
}

/// `lifelong/<plant>/io`.
pub fn io_key(plant: &PlantId) -> String {
    Topic::Io.key(plant)
}

/// `lifelong/<plant>/truth`.
pub fn truth_key(plant: &PlantId) -> String {
    Topic::Truth.key(plant)
}

/// `lifelong/<plant>/weights`.
pub fn weights_key(plant: &PlantId) -> String {
    Topic::Weights.key(plant)
}

/// `lifelong/<plant>/weights/latest`.
pub fn weights_latest_key(plant: &PlantId) -> String {
    Topic::WeightsLatest.key(plant)
}

/// `lifelong/<plant>/model`.
pub fn model_key(plant: &PlantId) -> String {
    Topic::Model.key(plant)
}

/// `lifelong/<plant>/metrics`.
pub fn metrics_key(plant: &PlantId) -> String {
    Topic::Metrics.key(plant)
}

/// `lifelong/<plant>/command`.
pub fn command_key(plant: &PlantId) -> String {
    Topic::Command.key(plant)
}

/// `lifelong/<plant>/command/latest`.
pub fn command_latest_key(plant: &PlantId) -> String {
    Topic::CommandLatest.key(plant)
}

/// `lifelong/<plant>/mpc/metrics`.
pub fn controller_metrics_key(plant: &PlantId) -> String {
    Topic::ControllerMetrics.key(plant)
}

/// `lifelong/<plant>/sim/metrics`.
pub fn loop_metrics_key(plant: &PlantId) -> String {
    Topic::LoopMetrics.key(plant)
}

/// `lifelong/<adapter>/fleet`.
pub fn fleet_key(adapter: &PlantId) -> String {
    Topic::Fleet.key(adapter)
}

/// Everything of every plant: what the recorder subscribes to by default.
pub fn everything_key() -> String {
    format!("{ROOT}/**")
}

/// The services, each of which holds a liveliness token while it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Service {
    /// The plant simulator.
    Sim,
    /// The adapter daemon.
    Adapter,
    /// The MCAP recorder.
    Recorder,
    /// The MCAP replay.
    Replay,
    /// The model predictive controller.
    Mpc,
}

impl Service {
    /// Every service.
    pub const ALL: [Service; 5] =
        [Service::Sim, Service::Adapter, Service::Recorder, Service::Replay, Service::Mpc];

    /// Its name in keys and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Service::Sim => "sim",
            Service::Adapter => "adapter",
            Service::Recorder => "recorder",
            Service::Replay => "replay",
            Service::Mpc => "mpc",
        }
    }
}

impl std::str::FromStr for Service {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Service::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| format!("unknown service '{s}' (known: sim, adapter, recorder, replay, mpc)"))
    }
}

/// The ids of a simulated fleet: `<prefix>-0000`, `<prefix>-0001`, ... (four digits at least).
///
/// # Errors
/// [`InvalidPlantId`] if the prefix makes an invalid id.
pub fn fleet_member(prefix: &PlantId, index: usize) -> Result<PlantId, InvalidPlantId> {
    PlantId::new(&format!("{prefix}-{index:04}"))
}

/// A set of plant ids, written as an id in which `*` stands for any run of characters
/// (`reactor2-*`, `*`): what one adapter process serves. Several
/// adapters share a fleet by disjoint patterns (`reactor2-0*`, `reactor2-1*`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PlantPattern(String);

/// Why a plant pattern was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("plant pattern '{0}' is not valid: a plant id in which '*' stands for any characters")]
pub struct InvalidPlantPattern(pub String);

impl PlantPattern {
    /// Checks a pattern: a plant id, but for `*`s (never two in a row).
    ///
    /// # Errors
    /// [`InvalidPlantPattern`] otherwise.
    pub fn new(pattern: &str) -> Result<Self, InvalidPlantPattern> {
        let literal_parts_ok = pattern.split('*').all(|part| part.is_empty() || PlantId::new(part).is_ok());
        if pattern.is_empty() || pattern.len() > 64 || pattern.contains("**") || !literal_parts_ok {
            return Err(InvalidPlantPattern(pattern.to_string()));
        }
        Ok(Self(pattern.to_string()))
    }

    /// The pattern as given.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The plant id this pattern names, when it has no `*`.
    pub fn single(&self) -> Option<PlantId> {
        PlantId::new(&self.0).ok()
    }

    /// True if `plant` is in the set.
    pub fn matches(&self, plant: &PlantId) -> bool {
        glob_match(self.0.as_bytes(), plant.as_str().as_bytes())
    }

    /// The chunk as a Zenoh key expression: `*` alone is Zenoh's one-chunk wildcard, a `*`
    /// inside a chunk is Zenoh's `$*`.
    fn chunk(&self) -> String {
        if self.0 == "*" {
            "*".into()
        } else {
            self.0.replace('*', "$*")
        }
    }

    /// The key expression of `topic` for every plant in the set.
    pub fn key_expr(&self, topic: Topic) -> String {
        format!("{ROOT}/{}/{}", self.chunk(), topic.suffix())
    }

    /// The key expression of every plant's liveliness token of `service`.
    pub fn liveliness_key_expr(&self, service: Service) -> String {
        format!("{ROOT}/{}/alive/{}", self.chunk(), service.as_str())
    }
}

impl std::fmt::Display for PlantPattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for PlantPattern {
    type Err = InvalidPlantPattern;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

/// `*` matches any run of bytes, everything else itself (iterative, with one backtrack point).
fn glob_match(pattern: &[u8], text: &[u8]) -> bool {
    let (mut p, mut t) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while t < text.len() {
        if p < pattern.len() && pattern[p] == b'*' {
            star = Some((p, t));
            p += 1;
        } else if p < pattern.len() && pattern[p] == text[t] {
            p += 1;
            t += 1;
        } else if let Some((sp, st)) = star {
            p = sp + 1;
            t = st + 1;
            star = Some((sp, st + 1));
        } else {
            return false;
        }
    }
    pattern[p..].iter().all(|&c| c == b'*')
}

/// The plant and service of a concrete liveliness key, if it is one of ours.
pub fn parse_liveliness_key(key: &str) -> Option<(PlantId, Service)> {
    let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
    let (plant, rest) = rest.split_once('/')?;
    let service = rest.strip_prefix("alive/")?.parse().ok()?;
    Some((PlantId::new(plant).ok()?, service))
}

/// `lifelong/<plant>/alive/<service>`: the liveliness token of `service` for `plant`.
pub fn liveliness_key(plant: &PlantId, service: Service) -> String {
    format!("{ROOT}/{plant}/alive/{}", service.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn every_key_is_distinct_and_parses_back() {
        let plant = PlantId::default();
        let mut keys: HashSet<String> = Topic::ALL.iter().map(|t| t.key(&plant)).collect();
        keys.extend(Service::ALL.iter().map(|s| liveliness_key(&plant, *s)));
        assert_eq!(keys.len(), Topic::ALL.len() + Service::ALL.len());
        for topic in Topic::ALL {
            assert_eq!(Topic::parse(&topic.key(&plant)), Some((plant.clone(), topic)));
        }
        assert_eq!(io_key(&plant), "lifelong/reactor2/io");
        assert_eq!(weights_latest_key(&plant), "lifelong/reactor2/weights/latest");
        assert_eq!(command_latest_key(&plant), "lifelong/reactor2/command/latest");
        // The adapter's metrics wildcard (`lifelong/*/metrics`) is one chunk: it does not
        // reach the controller's or the simulator's.
        assert_eq!(controller_metrics_key(&plant), "lifelong/reactor2/mpc/metrics");
        assert_eq!(Topic::parse("lifelong/reactor2/alive/sim"), None);
        assert_eq!(Topic::parse("other/reactor2/io"), None);
        assert_eq!(Topic::parse("lifelong/reactor2/io/extra"), None);
    }

    #[test]
    fn plants_do_not_share_keys() {
        let (a, b) = (PlantId::new("a").unwrap(), PlantId::new("b").unwrap());
        for t in Topic::ALL {
            assert_ne!(t.key(&a), t.key(&b));
        }
    }

    #[test]
    fn patterns_match_like_globs_and_become_zenoh_key_expressions() {
        let p = PlantPattern::new("reactor2-*").unwrap();
        let id = |s: &str| PlantId::new(s).unwrap();
        assert!(p.matches(&id("reactor2-0000")) && p.matches(&id("reactor2-")));
        assert!(!p.matches(&id("reactor2")) && !p.matches(&id("reactor3-0001")));
        assert_eq!(p.key_expr(Topic::Io), "lifelong/reactor2-$*/io");
        assert_eq!(PlantPattern::new("*").unwrap().key_expr(Topic::Io), "lifelong/*/io");
        let inner = PlantPattern::new("r*-1*").unwrap();
        assert!(inner.matches(&id("reactor2-1234")) && !inner.matches(&id("reactor2-0234")));
        assert!(inner.matches(&id("r-1")));
        assert_eq!(PlantPattern::new("reactor2").unwrap().single(), Some(id("reactor2")));
        assert_eq!(p.single(), None);
        for bad in ["", "a/*", "**", "a**b", "a b*", "$*"] {
            assert!(PlantPattern::new(bad).is_err(), "{bad}");
        }
        assert_eq!(fleet_member(&id("reactor2"), 7).unwrap(), id("reactor2-0007"));
        let key = liveliness_key(&id("reactor2-0003"), Service::Sim);
        assert_eq!(parse_liveliness_key(&key), Some((id("reactor2-0003"), Service::Sim)));
        assert_eq!(parse_liveliness_key("lifelong/x/io"), None);
    }

    #[test]
    fn bad_plant_ids_are_refused() {
        for bad in ["", "a/b", "*", "a b", "$x", "a?", "#", "**"] {
            assert!(PlantId::new(bad).is_err(), "{bad}");
        }
        assert!("reactor-2_b.1".parse::<PlantId>().is_ok());
    }
}
