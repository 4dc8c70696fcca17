//! Results out: per-cell fields as CSV and pictures.

pub mod campaigns;
pub mod changes;
pub mod compare;
pub mod fields;
pub mod fit;
pub mod html;
pub mod page;
pub mod plan;
pub mod plot;
pub mod posterior;
pub mod predict;
pub mod provenance;
pub mod sensitivity;
pub mod table;
pub mod table2;
pub mod text;
pub mod tir;

/// A record as JSON, checked to read back into its own type before it is written:
/// serde_json writes a non-finite number as `null`, which a number field does not
/// take back, so a record holding one would be written, reported as success, and
/// refused by every reader (predict, export, the index). Such a record is an error
/// naming the file instead.
pub fn record_json<T>(record: &T, path: &std::path::Path) -> Result<String, crate::io::IoError>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let text = serde_json::to_string_pretty(record)
        .map_err(|e| crate::io::IoError::in_file(path, format!("cannot write the record: {e}")))?;
    if let Err(e) = serde_json::from_str::<T>(&text) {
        return Err(crate::io::IoError::in_file(
            path,
            format!(
                "internal error (please report it): the record does not read back ({e}); a value in it is not finite; nothing written"
            ),
        ));
    }
    Ok(text)
}

#[cfg(test)]
mod record_tests {
    #[derive(Debug, serde::Serialize, serde::Deserialize)]
    struct R {
        x: f64,
        y: Option<f64>,
    }

    /// A non-finite number in a number field would be written as `null` and never
    /// read back (issue 31's hostile pass: fit.json with an interval end at ∞ made
    /// predict, export and the index fail after `fit` exited 0): refused, naming the
    /// file. An optional field takes `null` back as none.
    #[test]
    fn a_record_that_would_not_read_back_is_refused() {
        let p = std::path::Path::new("out/fit.json");
        let e = super::record_json(
            &R {
                x: f64::INFINITY,
                y: None,
            },
            p,
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("out/fit.json: "), "{e}");
        assert!(e.to_string().contains("does not read back"), "{e}");
        let ok = super::record_json(
            &R {
                x: 1.5,
                y: Some(f64::NAN),
            },
            p,
        )
        .unwrap();
        assert!(ok.contains("\"y\": null"), "{ok}");
    }
}
