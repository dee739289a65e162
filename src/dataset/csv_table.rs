//! Reading the numeric CSV tables of a dataset (poses.csv, jitter.csv,
//! imu.csv): a header line, then rows of numbers; columns by name.

use anyhow::{anyhow, Context, Result};
use std::path::Path;

/// A numeric CSV table.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Parses `text`; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<CsvTable> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| anyhow!("{origin}: empty file"))?
            .split(',')
            .map(|h| h.trim().to_string())
            .collect();
        let rows = lines
            .enumerate()
            .map(|(i, l)| {
                let row: Vec<f64> = l
                    .split(',')
                    .map(|v| v.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| anyhow!("{origin}: line {}: not numbers: '{l}'", i + 2))?;
                match row.len() == header.len() {
                    true => Ok(row),
                    false => Err(anyhow!(
                        "{origin}: line {}: {} fields, the header has {}",
                        i + 2,
                        row.len(),
                        header.len()
                    )),
                }
            })
            .collect::<Result<_>>()?;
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
        assert_eq!(e.to_string(), "y.csv: line 3: 1 fields, the header has 2");
        let e = CsvTable::parse("a\nx\n", "z.csv").unwrap_err();
        assert!(
            e.to_string().starts_with("z.csv: line 2: not numbers"),
            "{e}"
        );
        assert!(CsvTable::parse("", "e.csv").is_err());
    }
}
