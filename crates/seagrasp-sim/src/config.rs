//! TOML parsing with field paths in errors.

use crate::SimError;
use serde::de::DeserializeOwned;

/// Parses `text` into `T`, reporting the field path (`objects[2].length_m`) and the message
/// naming the offending value.
///
/// # Errors
/// [`SimError::Config`] with `source_name = source`.
pub fn parse_toml<T: DeserializeOwned>(text: &str, source: &str) -> Result<T, SimError> {
    let de = toml::Deserializer::parse(text).map_err(|e| SimError::Config {
        source_name: source.to_string(),
        field: "(syntax)".into(),
        value: String::new(),
        message: e.message().to_string(),
        source: Some(seagrasp_geometry::Cause::new(e)),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let message = e.inner().message().to_string();
        SimError::Config {
            source_name: source.to_string(),
            field: if path == "." {
                "(top level)".into()
            } else {
                path
            },
            value: String::new(),
            message,
            source: Some(seagrasp_geometry::Cause::new(e)),
        }
    })
}
