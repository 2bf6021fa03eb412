//! A settings file's text made typed settings: the TOML read with the position of every key, the
//! Zenoh keys taken apart, every unknown key named, and a value of the wrong type traced back to
//! its key and line.

use super::fields::field_names;
use crate::zenoh_config::ZenohSettings;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::ops::Range;
use toml::de::{DeTable, DeValue, Deserializer};
use toml::Spanned;

/// What is wrong in a settings file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FileFault {
    /// Not TOML.
    #[error("line {line}: not TOML: {message}")]
    Syntax {
        /// The line of the fault, from 1.
        line: usize,
        /// What the parser expected.
        message: String,
    },
    /// Keys the service does not take.
    #[error("{}; the settings are {}", describe(keys), known.join(", "))]
    Unknown {
        /// Each unknown key, with its line.
        keys: Vec<UnknownKey>,
        /// The keys the service takes.
        known: Vec<String>,
    },
    /// A value the key does not take (a string for a number, say, or one out of a list).
    #[error("line {line}: {}{message}", key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
    Value {
        /// The line of the value, from 1.
        line: usize,
        /// The key, dotted for a table's (`adapter.mu`), when the fault is at one.
        key: Option<String>,
        /// What is wrong.
        message: String,
    },
}

/// A key of a settings file that the service does not take.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownKey {
    /// The key.
    pub key: String,
    /// Its line, from 1.
    pub line: usize,
}

fn describe(keys: &[UnknownKey]) -> String {
    let one = |k: &UnknownKey| {
        format!("line {}: unknown setting `{}` (--{})", k.line, k.key, k.key.replace('_', "-"))
    };
    keys.iter().map(one).collect::<Vec<_>>().join("; ")
}

/// The settings of a file's `text`: the service's own (`S`, a struct that refuses unknown
/// fields) and the Zenoh keys beside them.
///
/// # Errors
/// A [`FileFault`] with the line, and the key where there is one.
pub fn parse<S: DeserializeOwned>(text: &str) -> Result<(S, ZenohSettings), FileFault> {
    let line = |span: Option<Range<usize>>| span.map_or(1, |s| line_of(text, s.start));
    let root = DeTable::parse(text)
        .map_err(|e| FileFault::Syntax { line: line(e.span()), message: e.message().to_string() })?;
    let span = root.span();
    let (mut own, mut zenoh) = (DeTable::new(), DeTable::new());
    for (key, value) in root.into_inner() {
        if ZenohSettings::KEYS.contains(&key.get_ref().as_ref()) {
            zenoh.insert(key, value);
        } else {
            own.insert(key, value);
        }
    }
    if let Some(known) = field_names::<S>() {
        let keys: Vec<UnknownKey> = own
            .keys()
            .filter(|k| !known.contains(&k.get_ref().as_ref()))
            .map(|k| UnknownKey { key: k.get_ref().to_string(), line: line_of(text, k.span().start) })
            .collect();
        if !keys.is_empty() {
            let known = known.iter().chain(&ZenohSettings::KEYS).map(|k| k.to_string()).collect();
            return Err(FileFault::Unknown { keys, known });
        }
    }
    let fault = |e: toml::de::Error| {
        let key = match (e.span(), DeTable::parse(text)) {
            (Some(at), Ok(root)) => key_at(root.get_ref(), &at),
            _ => None,
        };
        FileFault::Value { line: line(e.span()), key, message: e.message().to_string() }
    };
    let settings = S::deserialize(Deserializer::from(Spanned::new(span.clone(), own))).map_err(fault)?;
    let zenoh = ZenohSettings::deserialize(Deserializer::from(Spanned::new(span, zenoh))).map_err(fault)?;
    Ok((settings, zenoh))
}

/// The line, from 1, of the byte at `offset`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// The innermost key whose name or value spans `at`, dotted from the top (`adapter.gate.windows`).
fn key_at(table: &DeTable<'_>, at: &Range<usize>) -> Option<String> {
    let inside = |s: Range<usize>| s.start <= at.start && at.end <= s.end;
    for (key, value) in table.iter() {
        let nested = match value.get_ref() {
            DeValue::Table(t) => key_at(t, at),
            DeValue::Array(items) => items.iter().find_map(|item| match item.get_ref() {
                DeValue::Table(t) => key_at(t, at),
                _ => None,
            }),
            _ => None,
        };
        if let Some(inner) = nested {
            return Some(format!("{}.{inner}", key.get_ref()));
        }
        if inside(key.span()) || inside(value.span()) {
            return Some(key.get_ref().to_string());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zenoh_config::Mode;

    #[derive(Debug, Default, PartialEq, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct Inner {
        mu: f64,
    }

    #[derive(Debug, Default, PartialEq, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct Own {
        rate: f64,
        keys: Vec<String>,
        adapter: Inner,
    }

    #[test]
    fn the_zenoh_keys_are_taken_apart_from_the_services_own() {
        let text = "rate = 2\nmode = \"client\"\nconnect = \"tcp/127.0.0.1:7447\"\n[adapter]\nmu = 0.5\n";
        let (own, zenoh) = parse::<Own>(text).unwrap();
        assert_eq!(own, Own { rate: 2.0, keys: vec![], adapter: Inner { mu: 0.5 } });
        assert_eq!(zenoh.mode, Some(Mode::Client));
        assert_eq!(zenoh.connect.unwrap().into_vec(), ["tcp/127.0.0.1:7447"]);
    }

    #[test]
    fn every_unknown_key_is_named_with_its_line_and_flag() {
        let fault = parse::<Own>("out = 1\nrate = 1\nbogus_setting = 3\n").unwrap_err();
        let text = fault.to_string();
        for part in ["line 1: unknown setting `out`", "line 3: unknown setting `bogus_setting`"] {
            assert!(text.contains(part), "{text}");
        }
        assert!(text.contains("(--bogus-setting)") && text.contains("rate, keys, adapter, zenoh_config"));
    }

    #[test]
    fn a_wrong_value_is_traced_to_its_key_and_line() {
        let fault = parse::<Own>("rate = 1\n[adapter]\nmu = \"x\"\n").unwrap_err();
        let FileFault::Value { line, key, .. } = &fault else { panic!("{fault:?}") };
        assert_eq!((*line, key.as_deref()), (3, Some("adapter.mu")), "{fault}");
        let fault = parse::<Own>("[adapter]\nnu = 1\n").unwrap_err();
        assert!(fault.to_string().contains("nu"), "{fault}");
        let fault = parse::<Own>("mode = \"hub\"\n").unwrap_err();
        assert!(matches!(&fault, FileFault::Value { key: Some(k), .. } if k == "mode"), "{fault}");
        let fault = parse::<Own>("rate = = 1\n").unwrap_err();
        assert!(matches!(fault, FileFault::Syntax { line: 1, .. }), "{fault}");
    }
}
