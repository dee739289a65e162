//! The numeric CSV tables of a dataset (poses.csv, jitter.csv,
//! imu.csv): a header line, then rows of numbers; columns by name.

use super::tables::parse_csv;
use anyhow::{anyhow, Context, Result};
use std::path::Path;

/// A numeric CSV table.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Parses `text` (see `tables::parse_csv`); `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<CsvTable> {
        let (header, rows) = parse_csv(text).map_err(|e| anyhow!("{origin}: {e}"))?;
        Ok(CsvTable { header, rows })
    }

    /// Reads and parses a file.
    pub fn read(path: &Path) -> Result<CsvTable> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        CsvTable::parse(&text, &path.display().to_string())
    }

    /// The values of column `name`, or None when the table has no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_by_name_and_clear_errors() {
        let t = CsvTable::parse("frame,a,b\n0,1.5,-2\n1,2.5,3e-1\n", "x.csv").unwrap();
        assert_eq!(t.column("a"), Some(vec![1.5, 2.5]));
        assert_eq!(t.column("b"), Some(vec![-2.0, 0.3]));
        assert_eq!(t.column("c"), None);
        let e = CsvTable::parse("a,b\n1,2\n3\n", "y.csv").unwrap_err();
        assert_eq!(e.to_string(), "y.csv: line 3: 1 columns, header has 2");
        let e = CsvTable::parse("a\nx\n", "z.csv").unwrap_err();
        assert!(
            e.to_string() == "z.csv: line 2: invalid float literal",
            "{e}"
        );
        assert!(CsvTable::parse("", "e.csv").is_err());
    }
}
