//! Syntax errors: a `syn` parse failure turned into a [`SpecError`] that points where the
//! problem is (a missing `;` at the end of the code before it, an unbalanced delimiter at
//! the one left open), not only where the tokenizer or the parser gave up.

use crate::error::SpecError;
use crate::parse::{self, AstFile};
use crate::spec::Pos;

/// Parses the text `src` of file number `index` (named `file` in messages) into its AST.
pub(crate) fn parse_ast(src: &str, file: &str, index: usize) -> Result<AstFile, SpecError> {
    crate::limits::check_text(src, file)?;
    crate::limits::check_tokens(src, file)?;
    parse::parse_file_text(src, index).map_err(|e| {
        let msg = e.to_string();
        if msg == "cannot parse string into token stream" {
            let (pos, msg) = lex_error(src);
            return SpecError::at(file, src, pos, msg);
        }
        let span = e.span();
        let mut pos = parse::pos_of(span);
        if pos.line == 0 || span.byte_range().is_empty() {
            // No token (end of input): point just past the last non-blank character.
            pos = end_of_text(src);
        } else if msg.starts_with("expected") && starts_line(src, pos) {
            // A missing `;` and the like is reported at the next token; point where it is
            // missing instead: just after the previous code.
            pos = end_of_code_before(src, pos.line);
        }
        SpecError::at(file, src, pos, msg)
    })
}

/// Whether `pos` is the first non-blank character of its line.
fn starts_line(src: &str, pos: Pos) -> bool {
    src.lines()
        .nth(pos.line.saturating_sub(1))
        .is_some_and(|l| {
            l.chars()
                .take(pos.column.saturating_sub(1))
                .all(char::is_whitespace)
        })
}

/// The position just after the last code character on a line before `line` (ignoring
/// blank lines and `//` comments), or 1:1.
fn end_of_code_before(src: &str, line: usize) -> Pos {
    let lines: Vec<&str> = src.lines().collect();
    for l in (1..line).rev() {
        let text = lines.get(l - 1).copied().unwrap_or("");
        let code = text.split("//").next().unwrap_or("").trim_end();
        if !code.is_empty() {
            return Pos {
                file: 0,
                line: l,
                column: code.chars().count() + 1,
            };
        }
    }
    Pos {
        file: 0,
        line: 1,
        column: 1,
    }
}

/// The position just after the last non-blank character of `src`, or 1:1.
fn end_of_text(src: &str) -> Pos {
    let lines: Vec<&str> = src.lines().collect();
    for (i, l) in lines.iter().enumerate().rev() {
        let t = l.trim_end();
        if !t.is_empty() {
            return Pos {
                file: 0,
                line: i + 1,
                column: t.chars().count() + 1,
            };
        }
    }
    Pos {
        file: 0,
        line: 1,
        column: 1,
    }
}

/// Explains a tokenizer failure: an unbalanced delimiter, or else an invalid token.
fn lex_error(src: &str) -> (Pos, String) {
    let mut stack: Vec<(char, Pos)> = Vec::new();
    let mut chars = src.chars().peekable();
    let (mut line, mut column) = (1, 0);
    let mut in_string = false;
    while let Some(c) = chars.next() {
        column += 1;
        if c == '\n' {
            line += 1;
            column = 0;
            continue;
        }
        if in_string {
            if c == '\\' {
                chars.next();
                column += 1;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        let pos = Pos {
            file: 0,
            line,
            column,
        };
        match c {
            '"' => in_string = true,
            '/' if chars.peek() == Some(&'/') => {
                for d in chars.by_ref() {
                    if d == '\n' {
                        line += 1;
                        column = 0;
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                let mut prev = ' ';
                for d in chars.by_ref() {
                    column += 1;
                    if d == '\n' {
                        line += 1;
                        column = 0;
                    }
                    if prev == '*' && d == '/' {
                        break;
                    }
                    prev = d;
                }
            }
            '(' | '[' | '{' => stack.push((c, pos)),
            ')' | ']' | '}' => {
                let open = match c {
                    ')' => '(',
                    ']' => '[',
                    _ => '{',
                };
                match stack.pop() {
                    Some((o, _)) if o == open => {}
                    Some((o, p)) => {
                        return (
                            pos,
                            format!(
                                "mismatched `{c}`: the `{o}` opened at {}:{} is still open",
                                p.line, p.column
                            ),
                        );
                    }
                    None => return (pos, format!("unexpected `{c}` with nothing to close")),
                }
            }
            _ => {}
        }
    }
    match stack.pop() {
        Some((o, p)) => (p, format!("this `{o}` is never closed")),
        None => (
            Pos {
                file: 0,
                line: 1,
                column: 1,
            },
            "the spec cannot be tokenized (an invalid character, literal or comment)".to_string(),
        ),
    }
}
