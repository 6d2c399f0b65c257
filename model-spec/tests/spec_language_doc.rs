//! Every ```nmpc block of `docs/spec-language.md` parses and validates. A block with an
//! `include` gets the block that follows it as the included file.

use std::path::Path;

/// The fenced blocks of a Markdown text: (info string, body).
fn blocks(md: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut cur: Option<(String, String)> = None;
    for line in md.lines() {
        match (&mut cur, line.strip_prefix("```")) {
            (None, Some(tag)) => cur = Some((tag.trim().to_string(), String::new())),
            (Some(_), Some(_)) => out.extend(cur.take()),
            (Some((_, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(cur.is_none(), "unterminated code block");
    out
}

#[test]
fn every_nmpc_block_parses() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/spec-language.md");
    let md = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let blocks = blocks(&md);
    let mut checked = 0;
    for (i, (tag, body)) in blocks.iter().enumerate() {
        if tag != "nmpc" {
            continue;
        }
        let name = format!("docs/spec-language.md block {i}");
        let result = if body.contains("include \"") {
            let included = blocks.get(i + 1).map(|b| b.1.clone()).unwrap_or_default();
            let read = |file: &str| -> std::io::Result<String> {
                if file == "doc/main.nmpc" {
                    Ok(body.clone())
                } else if file == "doc/plant/mass.nmpc" {
                    Ok(included.clone())
                } else {
                    Err(std::io::ErrorKind::NotFound.into())
                }
            };
            tsov_model_spec::parse_with_loader("doc/main.nmpc", read).map(|l| l.spec)
        } else {
            tsov_model_spec::parse_str(body, &name)
        };
        if let Err(e) = result {
            panic!("{name} does not parse:\n{e}\n---\n{body}");
        }
        checked += 1;
    }
    assert!(checked >= 8, "only {checked} nmpc blocks found");
}
