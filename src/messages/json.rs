//! JSON has no NaN or infinity: serde_json writes them as `null`, Python's `json` as the bare
//! tokens `NaN`, `Infinity` and `-Infinity`. Both are read here as a missing number, so that
//! a non-finite value is refused as non-finite rather than as a syntax error.

use std::borrow::Cow;

/// `text` with the bare tokens `NaN`, `Infinity` and `-Infinity` outside string literals
/// replaced by `null`; borrowed unchanged when there are none.
pub(crate) fn non_finite_to_null(text: &str) -> Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        let token = ["-Infinity", "Infinity", "NaN"].into_iter().find(|t| rest.starts_with(t));
        if let Some(token) = token {
            out.push_str("null");
            rest = &rest[token.len()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::non_finite_to_null;

    #[test]
    fn bare_tokens_become_null_outside_strings_only() {
        assert_eq!(non_finite_to_null(r#"{"a":[1,NaN,-Infinity,Infinity]}"#), r#"{"a":[1,null,null,null]}"#);
        assert_eq!(non_finite_to_null(r#"{"NaN":"x\"NaN"}"#), r#"{"NaN":"x\"NaN"}"#);
        assert!(matches!(non_finite_to_null("[1,2]"), std::borrow::Cow::Borrowed(_)));
    }
}
