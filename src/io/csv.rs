//! A small, strict CSV line reader for the files users write by hand or export from
//! a spreadsheet: comma-separated, fields optionally in double quotes ("" inside
//! quotes is one quote), no field spanning lines. It exists so that a loader can
//! report every bad cell with its line before any table library sees the data.

/// Splits one line into fields; Err names the problem (an unterminated quote).
pub fn split_line(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut was_quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') if field.trim().is_empty() => {
                field.clear();
                quoted = true;
                was_quoted = true;
            }
            (false, ',') => {
                out.push(if was_quoted {
                    std::mem::take(&mut field)
                } else {
                    field.trim().to_string()
                });
                field.clear();
                was_quoted = false;
            }
            (false, c) => field.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    out.push(if was_quoted {
        field
    } else {
        field.trim().to_string()
    });
    Ok(out)
}

/// Quotes a field for writing when it needs it.
pub fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_plain_and_quoted_fields() {
        assert_eq!(split_line("a, b ,c").unwrap(), ["a", "b", "c"]);
        assert_eq!(
            split_line("\"x, y\",\"say \"\"hi\"\"\",").unwrap(),
            ["x, y", "say \"hi\"", ""]
        );
        assert!(split_line("\"open").is_err());
        assert_eq!(split_line(&quote("a,\"b\"")).unwrap(), ["a,\"b\""]);
    }
}
