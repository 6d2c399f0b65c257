//! Spec errors: a message at a file, line and column, shown with the source line.

use std::fmt;

use crate::spec::Pos;

/// An error in a spec file, at a 1-based line and column.
///
/// `Display` renders it deterministically as
///
/// ```text
/// specs/fish.nmpc:3:9: error: unknown name `psii`; did you mean `psi`?
///   |
/// 3 | der X = psii;
///   |         ^
/// ```
///
/// (the source excerpt is omitted when the line is not in the source, e.g. for I/O errors).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpecError {
    /// The name of the file the error is in: as given to [`crate::parse_str`] /
    /// [`crate::parse_file`], or an included file's ([`crate::Source::name`]).
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// What is wrong, in one sentence.
    pub message: String,
    /// The source line at `line` (empty when unavailable), for the excerpt.
    pub source_line: String,
}

impl SpecError {
    /// An error at `pos` of `src` (the source line is copied from `src`).
    pub fn at(file: &str, src: &str, pos: Pos, message: impl Into<String>) -> Self {
        let source_line = if pos.line >= 1 {
            src.lines().nth(pos.line - 1).unwrap_or("").to_string()
        } else {
            String::new()
        };
        SpecError {
            file: file.to_string(),
            line: pos.line,
            column: pos.column,
            message: message.into(),
            source_line,
        }
    }
}

/// Characters of a source line shown in an excerpt; a longer line is cut around the column.
const EXCERPT_WIDTH: usize = 100;

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: error: {}",
            self.file, self.line, self.column, self.message
        )?;
        if self.line == 0 || (self.source_line.is_empty() && self.column <= 1) {
            return Ok(());
        }
        let num = self.line.to_string();
        let pad = " ".repeat(num.len());
        // A long line is shown as a window around the column, `…` marking the cuts.
        let chars: Vec<char> = self.source_line.trim_end().chars().collect();
        let col = self.column.saturating_sub(1);
        let (from, to) = if chars.len() > EXCERPT_WIDTH {
            let from = col.saturating_sub(EXCERPT_WIDTH / 2).min(chars.len());
            (from, (from + EXCERPT_WIDTH).min(chars.len()))
        } else {
            (0, chars.len())
        };
        let mut shown: String = chars[from..to].iter().collect();
        let mut lead = String::new();
        if from > 0 {
            shown.insert(0, '…');
            lead.push(' ');
        }
        if to < chars.len() {
            shown.push('…');
        }
        // Keep tabs so the caret lines up under the offending character.
        lead.extend(
            chars
                .iter()
                .skip(from)
                .take(col.saturating_sub(from))
                .map(|&c| if c == '\t' { '\t' } else { ' ' }),
        );
        write!(f, "\n{pad} |\n{num} | {shown}\n{pad} | {lead}^")
    }
}

impl std::error::Error for SpecError {}

/// Levenshtein distance between two strings (in chars).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The closest candidate to `name`, if close enough to be a likely typo (a case-insensitive
/// match, or an edit distance of at most a third of the name's length, at least 1 for
/// names of two or more characters). Ties go
/// to the earliest candidate, so suggestions are deterministic.
pub fn did_you_mean<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<&'c str> {
    let n = name.chars().count();
    // A one-letter name is "close" to every other one-letter name: suggest only a case fix.
    let limit = if n <= 1 { 0 } else { (n / 3).max(1) };
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let d = if c.eq_ignore_ascii_case(name) {
            0
        } else {
            edit_distance(name, c)
        };
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `"; did you mean `x`?"` or `""`.
pub fn suggestion<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> String {
    did_you_mean(name, candidates)
        .map(|c| format!("; did you mean `{c}`?"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("psi", "psi"), 0);
    }

    #[test]
    fn suggestions() {
        assert_eq!(did_you_mean("psii", ["X", "psi", "u"]), Some("psi"));
        assert_eq!(did_you_mean("sqr", ["sqrt", "sin"]), Some("sqrt"));
        assert_eq!(did_you_mean("v_e", ["V_e", "X_e"]), Some("V_e"));
        assert_eq!(did_you_mean("zzzz", ["X", "psi"]), None);
        assert_eq!(did_you_mean("y", ["F", "x"]), None);
        assert_eq!(did_you_mean("x", ["F", "X"]), Some("X"));
    }

    #[test]
    fn long_lines_are_cut_around_the_column() {
        let src = format!("{}bad{}", "a + ".repeat(100), " + a".repeat(100));
        let pos = Pos {
            file: 0,
            line: 1,
            column: 401,
        };
        let e = SpecError::at("f.nmpc", &src, pos, "here").to_string();
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 4, "{e}");
        assert!(
            lines[2].starts_with("1 | …") && lines[2].ends_with('…'),
            "{e}"
        );
        assert!(lines[2].chars().count() < 110, "{e}");
        // The caret is under the `b` of `bad`.
        let caret = lines[3].chars().count() - 1;
        assert_eq!(lines[2].chars().nth(caret), Some('b'), "{e}");
    }

    #[test]
    fn display_has_excerpt_and_caret() {
        let src = "model m;\nder X = psii;\n";
        let pos = Pos {
            file: 0,
            line: 2,
            column: 9,
        };
        let e = SpecError::at("f.nmpc", src, pos, "bad");
        assert_eq!(
            e.to_string(),
            "f.nmpc:2:9: error: bad\n  |\n2 | der X = psii;\n  |         ^"
        );
    }
}
