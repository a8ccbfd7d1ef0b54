//! Reading a sequence whose length prefix a sender chose.

use serde::Deserialize;

/// A sequence read without trusting its length prefix for the allocation: serde's `Vec`
/// reserves room for as many elements as the prefix claims (capped by the bytes left), and an
/// element may take several times more memory than its smallest encoding, so a forged
/// prefix would make the decoder allocate far more than the message is long (enclose-fuzz's
/// allocation check found it). Growing as elements actually decode keeps it proportional.
pub(crate) fn grown<'de, D, T>(d: D) -> Result<Vec<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct Grow<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Grow<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a sequence")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let mut v = Vec::new();
            while let Some(x) = seq.next_element()? {
                v.push(x);
            }
            Ok(v)
        }
    }
    d.deserialize_seq(Grow(std::marker::PhantomData))
}
