//! The one place the CLI prints a command's result. Every command returns a [`Report`]: a
//! `Serialize` value that [`emit`] writes as one JSON document with `--json`, or as the text a
//! person reads otherwise. Progress bars and warnings go to stderr and never mix with it.

use anyhow::Result;
use serde::Serialize;
use std::fmt::Write;

/// How a report's JSON is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JsonLayout {
    /// One line (the default).
    Compact,
    /// Indented, one field a line.
    Pretty,
}

/// In which order a report's JSON object keys are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyOrder {
    /// Alphabetical at every level (the default: what `seagrasp` has always printed).
    Sorted,
    /// The order the report's types declare their fields.
    Declared,
}

/// A command's result.
pub trait Report: Serialize {
    /// Writes the human-readable form, every line ending in a newline.
    fn write_text(&self, out: &mut String) -> std::fmt::Result;

    /// The JSON layout of this report.
    fn json_layout(&self) -> JsonLayout {
        JsonLayout::Compact
    }

    /// The JSON key order of this report.
    fn key_order(&self) -> KeyOrder {
        KeyOrder::Sorted
    }
}

/// The report as JSON text, as `--json` prints it (without the final newline).
pub fn to_json(report: &impl Report) -> Result<String> {
    let pretty = report.json_layout() == JsonLayout::Pretty;
    Ok(match (report.key_order(), pretty) {
        (KeyOrder::Sorted, false) => serde_json::to_string(&serde_json::to_value(report)?)?,
        (KeyOrder::Sorted, true) => serde_json::to_string_pretty(&serde_json::to_value(report)?)?,
        (KeyOrder::Declared, false) => serde_json::to_string(report)?,
        (KeyOrder::Declared, true) => serde_json::to_string_pretty(report)?,
    })
}

/// Prints `report` on stdout: JSON when `json`, text otherwise.
pub fn emit(report: &impl Report, json: bool) -> Result<()> {
    if json {
        println!("{}", to_json(report)?);
    } else {
        let mut text = String::new();
        report.write_text(&mut text)?;
        print!("{text}");
    }
    Ok(())
}

/// A report with no text form beyond a fixed message (for commands whose text output is a file
/// or a single line).
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct Plain<T: Serialize> {
    /// What `--json` prints.
    pub value: T,
    /// What is printed otherwise.
    #[serde(skip)]
    pub text: String,
}

impl<T: Serialize> Report for Plain<T> {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        out.write_str(&self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Inner {
        z: u8,
        y: u8,
    }

    #[derive(Serialize)]
    struct Two {
        b: u8,
        a: Inner,
        #[serde(skip)]
        order: Option<KeyOrder>,
        #[serde(skip)]
        layout: Option<JsonLayout>,
    }

    impl Report for Two {
        fn write_text(&self, out: &mut String) -> std::fmt::Result {
            writeln!(out, "b = {}", self.b)
        }
        fn key_order(&self) -> KeyOrder {
            self.order.unwrap_or(KeyOrder::Sorted)
        }
        fn json_layout(&self) -> JsonLayout {
            self.layout.unwrap_or(JsonLayout::Compact)
        }
    }

    fn two(order: Option<KeyOrder>, layout: Option<JsonLayout>) -> Two {
        Two {
            b: 1,
            a: Inner { z: 2, y: 3 },
            order,
            layout,
        }
    }

    #[test]
    fn sorted_keys_are_alphabetical_at_every_level() {
        assert_eq!(
            to_json(&two(None, None)).unwrap(),
            r#"{"a":{"y":3,"z":2},"b":1}"#
        );
    }

    #[test]
    fn declared_keys_keep_the_struct_order() {
        assert_eq!(
            to_json(&two(Some(KeyOrder::Declared), None)).unwrap(),
            r#"{"b":1,"a":{"z":2,"y":3}}"#
        );
        assert_eq!(
            to_json(&two(Some(KeyOrder::Declared), Some(JsonLayout::Pretty))).unwrap(),
            "{\n  \"b\": 1,\n  \"a\": {\n    \"z\": 2,\n    \"y\": 3\n  }\n}"
        );
    }

    #[test]
    fn plain_prints_its_value_as_json_and_its_text_otherwise() {
        let p = Plain {
            value: [1, 2],
            text: "one, two\n".into(),
        };
        assert_eq!(to_json(&p).unwrap(), "[1,2]");
        let mut s = String::new();
        p.write_text(&mut s).unwrap();
        assert_eq!(s, "one, two\n");
    }
}
