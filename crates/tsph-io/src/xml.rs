//! The little XML this crate needs: attribute escaping, and finding tags in files it wrote itself.
//!
//! Not a general XML parser: no comments, CDATA or entities beyond the five predefined ones. It
//! reads what [`crate::vtu`] and [`crate::pvd`] write (and the same layout written by others).

/// Escape a string for use inside a double-quoted attribute value.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Undo [`escape`] (the five predefined entities).
pub(crate) fn unescape(s: &str) -> Result<String, String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let end = rest
            .find(';')
            .ok_or_else(|| format!("unterminated entity in {s:?}"))?;
        out.push(match &rest[..=end] {
            "&amp;" => '&',
            "&lt;" => '<',
            "&gt;" => '>',
            "&quot;" => '"',
            "&apos;" => '\'',
            e => return Err(format!("unknown entity {e}")),
        });
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// One start (or empty-element) tag found in a document.
pub(crate) struct Tag<'a> {
    /// Attributes, values unescaped, in document order.
    pub attrs: Vec<(String, String)>,
    /// Everything after the tag's closing `>`.
    pub rest: &'a str,
}

impl Tag<'_> {
    pub fn get(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// All start tags `<name ...>` / `<name .../>` in `doc`, in order.
pub(crate) fn tags<'a>(doc: &'a str, name: &str) -> Result<Vec<Tag<'a>>, String> {
    let open = format!("<{name}");
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(i) = doc[pos..].find(&open) {
        let start = pos + i + open.len();
        pos = start;
        // `<DataArrayX` is not `<DataArray`.
        match doc[start..].chars().next() {
            Some(c) if c.is_whitespace() || c == '>' || c == '/' => {}
            _ => continue,
        }
        let end = start
            + doc[start..]
                .find('>')
                .ok_or_else(|| format!("unterminated <{name}> tag"))?;
        let body = doc[start..end].trim_end_matches('/');
        out.push(Tag {
            attrs: parse_attrs(body)?,
            rest: &doc[end + 1..],
        });
        pos = end + 1;
    }
    Ok(out)
}

/// Parse `a="1" b='two'` into pairs.
fn parse_attrs(body: &str) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    let mut rest = body.trim_start();
    while !rest.is_empty() {
        let eq = rest
            .find('=')
            .ok_or_else(|| format!("attribute without value in {body:?}"))?;
        let key = rest[..eq].trim().to_string();
        let after = rest[eq + 1..].trim_start();
        let quote = after
            .chars()
            .next()
            .filter(|&c| c == '"' || c == '\'')
            .ok_or_else(|| format!("unquoted attribute {key} in {body:?}"))?;
        let close = after[1..]
            .find(quote)
            .ok_or_else(|| format!("unterminated attribute {key} in {body:?}"))?;
        out.push((key, unescape(&after[1..1 + close])?));
        rest = after[close + 2..].trim_start();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_round_trip() {
        let s = r#"a&b<c>"d"'e'"#;
        assert_eq!(unescape(&escape(s)).unwrap(), s);
    }

    #[test]
    fn finds_tags_and_attributes() {
        let doc = r#"<A x="1"/><AB y="2"><A  x = 'q&amp;' y="">text</A>"#;
        let t = tags(doc, "A").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].get("x"), Some("1"));
        assert_eq!(t[1].get("x"), Some("q&"));
        assert_eq!(t[1].get("y"), Some(""));
        assert!(t[1].rest.starts_with("text"));
    }
}
