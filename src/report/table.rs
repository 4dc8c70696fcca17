//! Every table the workbench writes goes out twice: CSV for eyes and spreadsheets,
//! Parquet for pandas, polars and R. Both are written to a temporary file and
//! renamed.

use crate::io::atomic::write_atomic;
use crate::io::IoError;
use polars::prelude::{CsvWriter, DataFrame, ParquetWriter, SerWriter};
use std::path::{Path, PathBuf};

/// Writes `df` as `STEM.csv` and `STEM.parquet` in `dir`; returns both paths.
pub fn write_table(df: &mut DataFrame, dir: &Path, stem: &str) -> Result<[PathBuf; 2], IoError> {
    let csv_path = dir.join(format!("{stem}.csv"));
    let pq_path = dir.join(format!("{stem}.parquet"));
    let mut csv = Vec::new();
    CsvWriter::new(&mut csv)
        .include_header(true)
        .finish(df)
        .map_err(|e| IoError::in_file(&csv_path, format!("cannot write the table: {e}")))?;
    let mut pq = Vec::new();
    ParquetWriter::new(&mut pq)
        .finish(df)
        .map_err(|e| IoError::in_file(&pq_path, format!("cannot write the table: {e}")))?;
    write_atomic(&csv_path, &csv)?;
    write_atomic(&pq_path, &pq)?;
    Ok([csv_path, pq_path])
}
