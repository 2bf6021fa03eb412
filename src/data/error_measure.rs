//! The error measure of every table: mean squared error of the normalised outputs, per output
//! and averaged over outputs, over each sequence after a 10 s washout (the first 100 samples),
//! then averaged over sequences.
//!
//! The washout discards the model's transient from its arbitrary initial state, as the paper
//! (after Terzi et al. 2021) does. Normalising by the training set's output ranges makes the
//! four outputs, whose units span 0.1 wt% to hundreds of kelvin, weigh alike.

use super::Normalisation;
use schemars::JsonSchema;
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// Samples discarded at the start of each sequence before the error measure (10 s of reactor
/// 2; a dataset's manifest carries its own).
pub const WASHOUT_SAMPLES: usize = 100;

/// Per-output and average MSE of normalised outputs, each output under the plant's own name.
/// In JSON an object `{"<output>": mse, ..., "avg": mean}` in output order.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputErrors {
    names: Vec<String>,
    values: Vec<f64>,
    /// Mean over the outputs.
    pub avg: f64,
}

impl OutputErrors {
    /// From per-output values under their names; the average is their mean.
    pub fn new<S: AsRef<str>>(names: &[S], values: Vec<f64>) -> Self {
        assert_eq!(names.len(), values.len(), "one name per output");
        let avg = values.iter().sum::<f64>() / values.len().max(1) as f64;
        Self { names: names.iter().map(|n| n.as_ref().to_string()).collect(), values, avg }
    }

    /// The per-output values in output order.
    pub fn per_output(&self) -> &[f64] {
        &self.values
    }

    /// Names of the per-output values, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The value of the output called `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.values[i])
    }

    /// (name, value) pairs in output order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.names.iter().map(String::as_str).zip(self.values.iter().copied())
    }
}

impl Serialize for OutputErrors {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.values.len() + 1))?;
        for (name, value) in self.iter() {
            map.serialize_entry(name, &value)?;
        }
        map.serialize_entry("avg", &self.avg)?;
        map.end()
    }
}

impl<'de> Deserialize<'de> for OutputErrors {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ErrorsVisitor;
        impl<'de> Visitor<'de> for ErrorsVisitor {
            type Value = OutputErrors;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of per-output errors and their \"avg\"")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<OutputErrors, A::Error> {
                let (mut names, mut values, mut avg) = (Vec::new(), Vec::new(), None);
                while let Some((name, value)) = map.next_entry::<String, f64>()? {
                    if name == "avg" {
                        avg = Some(value);
                    } else {
                        names.push(name);
                        values.push(value);
                    }
                }
                let avg = avg.ok_or_else(|| serde::de::Error::missing_field("avg"))?;
                Ok(OutputErrors { names, values, avg })
            }
        }
        deserializer.deserialize_map(ErrorsVisitor)
    }
}

impl JsonSchema for OutputErrors {
    fn schema_name() -> Cow<'static, str> {
        "OutputErrors".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "Per-output MSE of normalised outputs under each output's name, and their mean `avg`.",
            "type": "object",
            "properties": { "avg": { "type": "number" } },
            "required": ["avg"],
            "additionalProperties": { "type": "number" }
        })
    }
}

/// Per-output MSE of one sequence in normalised units, after `washout` samples.
/// `predicted` and `measured` are physical outputs of the same length.
pub fn sequence_mse(
    predicted: &[Vec<f64>],
    measured: &[Vec<f64>],
    normalisation: &Normalisation,
    washout: usize,
) -> Vec<f64> {
    assert_eq!(predicted.len(), measured.len(), "prediction and measurement lengths differ");
    assert!(predicted.len() > washout, "sequence not longer than the washout");
    let mut sum = vec![0.0; normalisation.n_outputs()];
    for (p, m) in predicted.iter().zip(measured).skip(washout) {
        let (p, m) = (normalisation.output(p), normalisation.output(m));
        for (s, (p, m)) in sum.iter_mut().zip(p.iter().zip(&m)) {
            *s += (p - m).powi(2);
        }
    }
    let n = (predicted.len() - washout) as f64;
    sum.iter().map(|s| s / n).collect()
}

/// The table measure over several sequences: the mean of their per-output MSEs, under the
/// outputs' names.
pub fn mean_over_sequences<S: AsRef<str>>(per_sequence: &[Vec<f64>], names: &[S]) -> OutputErrors {
    let mut sum = vec![0.0; names.len()];
    for e in per_sequence {
        for (s, v) in sum.iter_mut().zip(e) {
            *s += v;
        }
    }
    OutputErrors::new(names, sum.iter().map(|s| s / per_sequence.len().max(1) as f64).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn washout_is_skipped_and_units_are_normalised() {
        let n = Normalisation {
            input_min: vec![0.0; 6],
            input_max: vec![1.0; 6],
            output_min: vec![0.0; 4],
            output_max: vec![2.0, 4.0, 2.0, 2.0],
        };
        let measured = vec![vec![1.0; 4]; 4];
        let mut predicted = measured.clone();
        predicted[0] = vec![100.0; 4]; // inside the washout: ignored
        predicted[2][1] = 2.0; // one sample off by 1 physical unit = 0.5 normalised
        let e = sequence_mse(&predicted, &measured, &n, 1);
        assert_eq!(e, [0.0, 0.25 / 3.0, 0.0, 0.0]);
        let table = mean_over_sequences(&[e, vec![0.0; 4]], &["H2", "xA2", "xB2", "T2"]);
        let xa2 = table.get("xA2").unwrap();
        assert!((xa2 - 0.125 / 3.0).abs() < 1e-15);
        assert!((table.avg - xa2 / 4.0).abs() < 1e-15);
    }

    #[test]
    fn json_keys_are_the_outputs_names_in_order_then_avg() {
        let e = OutputErrors::new(&["h1", "h2"], vec![1.0, 3.0]);
        let text = serde_json::to_string(&e).unwrap();
        assert_eq!(text, r#"{"h1":1.0,"h2":3.0,"avg":2.0}"#);
        assert_eq!(serde_json::from_str::<OutputErrors>(&text).unwrap(), e);
        assert!(serde_json::from_str::<OutputErrors>(r#"{"h1":1.0}"#).is_err());
    }
}
