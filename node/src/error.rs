//! A Zenoh error as an error type of its own: `zenoh::Error` is a boxed trait object, which
//! `anyhow` and `thiserror` cannot take by `?` or `#[from]`.

/// What Zenoh said went wrong.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ZenohError(String);

impl From<zenoh::Error> for ZenohError {
    fn from(e: zenoh::Error) -> Self {
        Self(e.to_string())
    }
}
