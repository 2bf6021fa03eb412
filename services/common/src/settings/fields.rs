//! The keys a serde struct takes, read from its `Deserialize` implementation itself: a file's
//! unknown keys are then all named at once, not only the first that serde meets.

use serde::de::{self, DeserializeOwned, Visitor};

/// The field names `T` deserializes from (after `rename`), or None when `T` is no struct.
pub fn field_names<T: DeserializeOwned>() -> Option<&'static [&'static str]> {
    let mut fields = None;
    let _ = T::deserialize(FieldProbe(&mut fields));
    fields
}

/// A deserializer that holds no data: asked for a struct, it keeps the struct's field names
/// and fails, as it does for anything else.
struct FieldProbe<'a>(&'a mut Option<&'static [&'static str]>);

impl<'de> de::Deserializer<'de> for FieldProbe<'_> {
    type Error = de::value::Error;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not a struct"))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Self::Error> {
        *self.0 = Some(fields);
        Err(de::Error::custom("fields read"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Two {
        speed: f64,
        #[serde(rename = "loop")]
        repeat: bool,
    }

    #[test]
    fn a_structs_keys_are_its_serialized_field_names() {
        assert_eq!(field_names::<Two>(), Some(&["speed", "loop"][..]));
        assert_eq!(field_names::<Vec<String>>(), None);
    }
}
