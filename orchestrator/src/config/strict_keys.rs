//! Refusing unknown keys in a struct that embeds another with `#[serde(flatten)]`, where serde's
//! `deny_unknown_fields` does not work: [`NoOtherKeys`], flattened as the struct's last field,
//! receives the keys no other field took and refuses the first, with serde's own message
//! ("unknown field `x`, expected one of `a`, `b`, …").

use std::marker::PhantomData;

/// The keys a struct reads, for the message naming them.
pub trait KnownKeys {
    /// Every key, in the struct's order.
    fn known_keys() -> &'static [&'static str];
}

/// Flattened last into `T`, refuses any key `T`'s fields (and its other flattened parts) left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoOtherKeys<T>(PhantomData<T>);

impl<T> Default for NoOtherKeys<T> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

impl<'de, T: KnownKeys> serde::Deserialize<'de> for NoOtherKeys<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Refuse<T>(PhantomData<T>);
        impl<'de, T: KnownKeys> serde::de::Visitor<'de> for Refuse<T> {
            type Value = NoOtherKeys<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("no keys beyond the known ones")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                match map.next_key::<String>()? {
                    Some(key) => Err(serde::de::Error::unknown_field(&key, T::known_keys())),
                    None => Ok(NoOtherKeys(PhantomData)),
                }
            }
        }
        d.deserialize_map(Refuse(PhantomData))
    }
}

impl<T> serde::Serialize for NoOtherKeys<T> {
    /// Nothing: flattened, it adds no key.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        s.serialize_map(Some(0))?.end()
    }
}
