//! Points files: one sample a line, whitespace-separated numbers, `#` starts a comment.
//!
//! Used by `texmap sample --points`, `texmap volume --points` and `texmap noise --points`.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// Parses points text with exactly `columns` numbers a line.
///
/// Blank lines and comments are skipped. `nan`, `inf` and `-inf` parse (the features
/// define what they do with them). `source` names the input in error messages.
pub fn parse_points(text: &str, columns: usize, source: &str) -> Result<Vec<Vec<f64>>> {
    let mut points = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != columns {
            bail!(
                "{source}:{}: expected {columns} numbers, found {} in {:?}",
                index + 1,
                fields.len(),
                raw.trim()
            );
        }
        let mut point = Vec::with_capacity(columns);
        for field in fields {
            let value: f64 = field.parse().map_err(|_| {
                anyhow::anyhow!("{source}:{}: {field:?} is not a number", index + 1)
            })?;
            point.push(value);
        }
        points.push(point);
    }
    Ok(points)
}

/// Host bytes a point costs from its parsed row to the results (the row, its f32 copy, the
/// backends' results and a comparison's reference, bounds and fields): an estimate.
const BYTES_PER_POINT: u64 = 1024;

/// Reads and parses a points file (see [`parse_points`]). The file is sized first: a directory
/// is named as such, and a file whose points would not fit the host memory budget
/// ([`crate::budget`]) is refused with the numbers before it is read.
pub fn read_points(path: &Path, columns: usize) -> Result<Vec<Vec<f64>>> {
    if path.is_dir() {
        bail!("points file {}: is a directory", path.display());
    }
    if let Ok(meta) = std::fs::metadata(path) {
        // Every number takes at least one character and one separator.
        let most = meta.len() / (2 * columns as u64).max(1);
        crate::budget::Estimate::host(meta.len() + most * BYTES_PER_POINT).check(
            &format!(
                "points file {} ({} bytes, up to {most} points)",
                path.display(),
                meta.len()
            ),
            None,
        )?;
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read points file {}", path.display()))?;
    parse_points(&text, columns, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_comments_blank_lines_and_specials() {
        let pts = parse_points("# header\n0.5 0.25\n\n  1 -2 # tail\nnan inf\n", 2, "t").unwrap();
        assert_eq!(pts.len(), 3);
        assert_eq!(pts[1], vec![1.0, -2.0]);
        assert!(pts[2][0].is_nan() && pts[2][1].is_infinite());
    }

    #[test]
    fn a_directory_is_named() {
        let err = read_points(&std::env::temp_dir(), 2).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
    }

    #[test]
    fn malformed_line_is_named() {
        let err = parse_points("0 0\n0 zero\n", 2, "pts.txt").unwrap_err();
        assert!(err.to_string().contains("pts.txt:2"), "{err}");
        let err = parse_points("0 0 0\n", 2, "pts.txt").unwrap_err();
        assert!(err.to_string().contains("expected 2 numbers"), "{err}");
    }
}
