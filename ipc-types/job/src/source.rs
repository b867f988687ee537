//! Where a job value came from: the job file's text, and errors that point at its line (`file:line: …`).

use std::ops::Range;
use std::path::PathBuf;

/// Errors reading a job file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file cannot be read.
    #[error("cannot read job file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, missing field, wrong type), or a G-code error in the program.
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    /// Several errors in the G-code program: one `file:line: message` line each (at most
    /// [`trajectory::gcode::MAX_ERRORS`], then how many more). A single G-code error is [`JobError::Parse`].
    #[error("{}", trajectory::error::located_lines(file, errors, *omitted))]
    Program {
        /// The program file.
        file: String,
        /// The errors in source order.
        errors: Vec<trajectory::GcodeError>,
        /// Errors found beyond the reported ones.
        omitted: usize,
    },
    /// A value outside its allowed range.
    #[error("{file}:{line}: {key} = {value} is invalid: allowed {allowed}")]
    Invalid {
        file: String,
        line: usize,
        key: String,
        value: String,
        allowed: String,
    },
}

impl JobError {
    /// An out-of-range error located at `key` (dotted path) in the source.
    pub fn invalid(
        src: &JobSource,
        key: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        JobError::Invalid {
            file: src.file.clone(),
            line: src.line_of(key),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The text of a job file with what is needed to point at a line.
#[derive(Debug, Clone)]
pub struct JobSource {
    /// File name as given.
    pub file: String,
    /// Full text.
    pub text: String,
}

impl JobSource {
    /// 1-based line of a byte offset.
    pub fn line_at(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .bytes()
            .filter(|b| *b == b'\n')
            .count()
            + 1
    }

    /// 1-based line where the dotted `key` is defined (its table header if the key is missing, else line 1).
    pub fn line_of(&self, key: &str) -> usize {
        let Ok(doc) = toml_edit::Document::parse(self.text.as_str()) else {
            return 1;
        };
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best: Option<Range<usize>> = None;
        for part in key.split('.') {
            let next = match item {
                toml_edit::Item::Table(t) => t.get(part),
                toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
                    t.get(part).map(|_| &item[part])
                }
                _ => None,
            };
            match next {
                Some(n) => {
                    let span = match n {
                        toml_edit::Item::Table(t) => t.span(),
                        other => other.span(),
                    };
                    // For a key inside a table, prefer the key's own span.
                    if let toml_edit::Item::Table(t) = item {
                        if let Some((k, _)) = t.get_key_value(part) {
                            if let Some(ks) = k.span() {
                                best = Some(ks);
                                item = n;
                                continue;
                            }
                        }
                    }
                    if span.is_some() {
                        best = span;
                    }
                    item = n;
                }
                None => break,
            }
        }
        best.map(|r| self.line_at(r.start)).unwrap_or(1)
    }

    /// A TOML deserialisation error located at its line; a wrong value (e.g. a string for a number), which toml
    /// reports without its key, is prefixed with the dotted key of its line.
    pub fn toml_error(&self, e: &toml::de::Error) -> JobError {
        let line = e.span().map(|s| self.line_at(s.start)).unwrap_or(1);
        let mut message = e.message().trim().to_string();
        if let Some(key) = key_of_line(&self.text, line) {
            if !message.contains(&key) {
                message = format!("{key}: {message}");
            }
        }
        JobError::Parse {
            file: self.file.clone(),
            line,
            message,
        }
    }
}

/// The dotted key (`section.key`) of a `key = value` line of a TOML text (1-based `line`), if it is one.
fn key_of_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let l = lines.get(line.checked_sub(1)?)?.trim();
    let (k, _) = l.split_once('=')?;
    let k = k.trim();
    if k.is_empty()
        || !k
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return None;
    }
    let section = lines[..line - 1].iter().rev().find_map(|l| {
        l.trim()
            .strip_prefix('[')
            .and_then(|r| r.split(']').next())
            .map(|s| s.trim_matches(['[', ' ']).to_string())
    });
    Some(match section {
        Some(s) if !s.is_empty() => format!("{s}.{k}"),
        _ => k.to_string(),
    })
}
