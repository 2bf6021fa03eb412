//! Settings tables that are on by default: a key left out takes the default setting's value,
//! `false` turns the table off, and a table turns it on with its own values. So a settings
//! file that changes one number (`[adapter] mu = 1`) keeps the rest of the default setting,
//! and turning a part off is written, never implied.

use schemars::JsonSchema;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// A settings table that is on by default, as written: `false` (off) or the table.
#[derive(JsonSchema)]
#[serde(untagged)]
#[schemars(rename = "{T}OrOff")]
// Only its JSON schema is used: the functions below read and write the values.
#[allow(dead_code)]
pub(super) enum Switch<T> {
    /// `false`: off.
    #[schemars(extend("const" = false))]
    Off(bool),
    /// On, with these settings.
    On(T),
}

/// Writes `None` as `false` and `Some(table)` as the table.
pub(super) fn serialize<S: Serializer, T: Serialize>(value: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
    match value {
        Some(table) => table.serialize(s),
        None => s.serialize_bool(false),
    }
}

/// Reads `false` (or JSON's `null`) as `None` and a table as `Some`; `true` is refused, as it
/// would not say which settings.
pub(super) fn deserialize<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    d.deserialize_any(SwitchVisitor(PhantomData))
}

struct SwitchVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for SwitchVisitor<T> {
    type Value = Option<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a table of settings, or false to turn it off")
    }

    fn visit_bool<E: de::Error>(self, on: bool) -> Result<Self::Value, E> {
        match on {
            false => Ok(None),
            true => Err(E::custom(
                "true does not say which settings: write a table, leave the key out for the default's, or false to turn it off",
            )),
        }
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
        T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Some)
    }
}
