//! Points files: one sample a line, whitespace-separated numbers, `#` starts a comment.
//!
//! Used by `texmap sample --points`, `texmap volume --points` and `texmap noise --points`.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// What is wrong with a points file's text (a count of numbers, a word that is not a number,
/// no points at all), naming the file and line: the command line's bad usage (exit 2), where
/// a file that cannot be read is a runtime failure.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PointsSyntax(pub String);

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
            return Err(PointsSyntax(format!(
                "{source}:{}: expected {columns} numbers, found {} in {:?}",
                index + 1,
                fields.len(),
                raw.trim()
            ))
            .into());
        }
        let mut point = Vec::with_capacity(columns);
        for field in fields {
            let value: f64 = field.parse().map_err(|_| {
                PointsSyntax(format!("{source}:{}: {field:?} is not a number", index + 1))
            })?;
            point.push(value);
        }
        points.push(point);
    }
    Ok(points)
}

/// Parses points text whose lines all have one of the `allowed` counts of numbers (the first
/// line decides which); a line with another count is an error naming it.
pub fn parse_points_any(text: &str, allowed: &[usize], source: &str) -> Result<Vec<Vec<f64>>> {
    let first = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").split_whitespace().count())
        .find(|&n| n > 0);
    let columns = match first {
        None => return Ok(Vec::new()),
        Some(n) if allowed.contains(&n) => n,
        Some(n) => {
            let (index, raw) = text
                .lines()
                .enumerate()
                .find(|(_, l)| !l.split('#').next().unwrap_or("").trim().is_empty())
                .unwrap_or((0, ""));
            let names: Vec<String> = allowed.iter().map(|a| a.to_string()).collect();
            return Err(PointsSyntax(format!(
                "{source}:{}: expected {} numbers, found {n} in {:?}",
                index + 1,
                names.join(" or "),
                raw.trim()
            ))
            .into());
        }
    };
    parse_points(text, columns, source)
}

/// The number count of the first point line of `path` (None: no points), for choosing how to
/// read it; errors as [`read_points`].
pub fn first_columns(path: &Path) -> Result<Option<usize>> {
    if path.is_dir() {
        bail!("points file {}: is a directory", path.display());
    }
    use std::io::BufRead;
    let f = std::fs::File::open(path)
        .with_context(|| format!("cannot read points file {}", path.display()))?;
    for line in std::io::BufReader::new(f).lines() {
        let line = line.with_context(|| format!("cannot read points file {}", path.display()))?;
        let n = line
            .split('#')
            .next()
            .unwrap_or("")
            .split_whitespace()
            .count();
        if n > 0 {
            return Ok(Some(n));
        }
    }
    Ok(None)
}

/// [`read_points`] for files of any of the `allowed` column counts ([`parse_points_any`]).
pub fn read_points_any(path: &Path, allowed: &[usize]) -> Result<Vec<Vec<f64>>> {
    if let Ok(meta) = std::fs::metadata(path) {
        let n = meta.len() / 4;
        crate::budget::Estimate::host(meta.len() + n * BYTES_PER_POINT).check(
            &format!("points file {} ({} bytes)", path.display(), meta.len()),
            None,
        )?;
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read points file {}", path.display()))?;
    parse_points_any(&text, allowed, &path.display().to_string())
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
    fn lod_files_take_2_3_or_6_columns_and_name_the_line() {
        let p = parse_points_any("0 0 1.5\n1 1 2\n", &[2, 3, 6], "t").unwrap();
        assert_eq!(p[1], vec![1.0, 1.0, 2.0]);
        let e = parse_points_any("0 0 1 2\n", &[2, 3, 6], "t").unwrap_err();
        assert!(
            e.to_string()
                .contains("t:1: expected 2 or 3 or 6 numbers, found 4"),
            "{e}"
        );
        let e = parse_points_any("0 0 1 2 3 4\n# c\n0 0 1\n", &[2, 3, 6], "t").unwrap_err();
        assert!(
            e.to_string().contains("t:3: expected 6 numbers, found 3"),
            "{e}"
        );
    }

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
