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
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 5] =
        [Topic::Io, Topic::Truth, Topic::Weights, Topic::WeightsLatest, Topic::Metrics];

    fn suffix(self) -> &'static str {
        match self {
            Topic::Io => "io",
            Topic::Truth => "truth",
            Topic::Weights => "weights",
            Topic::WeightsLatest => "weights/latest",
            Topic::Metrics => "metrics",
        }
    }

    /// The key of this topic for `plant`.
    pub fn key(self, plant: &PlantId) -> String {
        format!("{ROOT}/{plant}/{}", self.suffix())
    }

    /// The file under `schemas/` describing this topic's messages.
    pub fn schema_file(self) -> &'static str {
        match self {
            Topic::Io => "io.schema.json",
            Topic::Truth => "truth.schema.json",
            Topic::Weights | Topic::WeightsLatest => "weights.schema.json",
            Topic::Metrics => "metrics.schema.json",
        }
    }

    /// The schema's name as recorded (the message type).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Io => "lifelong.IoSample",
            Topic::Truth => "lifelong.Truth",
            Topic::Weights | Topic::WeightsLatest => "lifelong.Weights",
            Topic::Metrics => "lifelong.Metrics",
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

/// `lifelong/<plant>/metrics`.
pub fn metrics_key(plant: &PlantId) -> String {
    Topic::Metrics.key(plant)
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
}

impl Service {
    /// Every service.
    pub const ALL: [Service; 4] = [Service::Sim, Service::Adapter, Service::Recorder, Service::Replay];

    /// Its name in keys and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Service::Sim => "sim",
            Service::Adapter => "adapter",
            Service::Recorder => "recorder",
            Service::Replay => "replay",
        }
    }
}

impl std::str::FromStr for Service {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Service::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| format!("unknown service '{s}' (known: sim, adapter, recorder, replay)"))
    }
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
    fn bad_plant_ids_are_refused() {
        for bad in ["", "a/b", "*", "a b", "$x", "a?", "#", "**"] {
            assert!(PlantId::new(bad).is_err(), "{bad}");
        }
        assert!("reactor-2_b.1".parse::<PlantId>().is_ok());
    }
}
