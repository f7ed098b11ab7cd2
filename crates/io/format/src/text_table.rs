//! Rows of numbers in text files (`joints.txt`, text `IMU.data`):
//! separators are whitespace, commas and semicolons; square brackets are
//! ignored; a header line (first non-empty line that is not numeric) and
//! `#` comments are skipped.

use crate::error::IoError;
use std::path::Path;

/// A number as written: an integer literal keeps full int64 precision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TextNumber {
    /// An integer literal.
    Int(i64),
    /// Any other number.
    Float(f64),
}

impl TextNumber {
    /// The value as f64.
    pub fn as_f64(self) -> f64 {
        match self {
            TextNumber::Int(i) => i as f64,
            TextNumber::Float(f) => f,
        }
    }

    fn parse(token: &str) -> Option<Self> {
        if let Ok(i) = token.parse::<i64>() {
            return Some(TextNumber::Int(i));
        }
        token.parse::<f64>().ok().map(TextNumber::Float)
    }
}

/// Parses rows of exactly `width` numbers; returns (1-based line, row).
pub fn parse_number_rows(
    path: &Path,
    text: &str,
    width: usize,
) -> Result<Vec<(usize, Vec<TextNumber>)>, IoError> {
    let mut rows = Vec::new();
    let mut seen_content = false;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.split('#').next().unwrap_or("");
        let cleaned: String = line
            .chars()
            .map(|c| {
                if matches!(c, '[' | ']' | ',' | ';') {
                    ' '
                } else {
                    c
                }
            })
            .collect();
        let tokens: Vec<&str> = cleaned.split_whitespace().collect();
        if tokens.is_empty() {
            continue;
        }
        let parsed: Option<Vec<TextNumber>> = tokens.iter().map(|t| TextNumber::parse(t)).collect();
        let Some(row) = parsed else {
            if !seen_content {
                seen_content = true;
                continue; // the header line
            }
            return Err(IoError::malformed(
                path,
                format!("line {line_no}: not a row of numbers: {:?}", line.trim()),
            ));
        };
        seen_content = true;
        if row.len() != width {
            return Err(IoError::malformed(
                path,
                format!("line {line_no}: {} values, expected {width}", row.len()),
            ));
        }
        rows.push((line_no, row));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separators_brackets_and_header() {
        let p = Path::new("joints.txt");
        let t = "time j1 j2\n[1, 2.5; 3]\n\n4 5 6 # comment\n";
        let rows = parse_number_rows(p, t, 3).expect("valid");
        assert_eq!(rows.len(), 2);
        assert_eq!(
            rows[0].1,
            vec![
                TextNumber::Int(1),
                TextNumber::Float(2.5),
                TextNumber::Int(3)
            ]
        );
        assert_eq!(rows[1].0, 4);
        let err = parse_number_rows(p, "1 2 3\n1 2\n", 3).expect_err("short row");
        assert!(err.to_string().contains("line 2"), "{err}");
        assert!(parse_number_rows(p, "1 2 3\nx y z\n", 3).is_err());
    }
}
