//! `--golden FILE.png` on the commands that write images (`sample`, `volume --slice`, `noise`):
//! the written output against a checked-in golden under `--tolerance`, the error mask and heatmap
//! written next to the output, exit 1 when over. `--update-golden` writes the golden instead.
//! Headless CI rendering on lavapipe is its user.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::compare::parse_tolerance_bits;
use super::{usage, Outcome};
use crate::compare::{compare, heatmap_image, image_bits, mask_image, Field};

/// The golden-image flags, shared by every command that writes an image.
#[derive(Debug, Clone, clap::Args)]
pub struct GoldenArgs {
    /// Compare the written image with this golden PNG; the mask and heatmap go next to the
    /// output as NAME-mask.png and NAME-heatmap.png; exit 1 when it is over the tolerance.
    #[arg(long, value_name = "FILE.png")]
    pub golden: Option<PathBuf>,
    /// Write the output as the golden (creating its folder) instead of comparing.
    #[arg(long, requires = "golden")]
    pub update_golden: bool,
    /// Tolerance against the golden: `exact`, `lsb:N` (N steps of the files' bit depth) or
    /// `abs:EPS`.
    #[arg(long, value_name = "TOL", default_value = "exact", requires = "golden")]
    pub tolerance: String,
}

impl GoldenArgs {
    /// Checked before the command runs: a golden needs a PNG output and a valid tolerance.
    pub fn validate(&self, output: Option<&Path>) -> Result<()> {
        if self.golden.is_none() {
            return Ok(());
        }
        let out = output.ok_or_else(|| {
            usage(anyhow::anyhow!(
                "--golden needs an image output (-o OUT.png)"
            ))
        })?;
        if !out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
        {
            return Err(usage(anyhow::anyhow!(
                "--golden compares PNG images: -o {} is not a .png",
                out.display()
            )));
        }
        parse_tolerance_bits(&self.tolerance, 8).map_err(usage)?;
        let golden = self.golden.as_deref().unwrap_or(out);
        if !self.update_golden && same_file(out, golden) {
            return Err(usage(anyhow::anyhow!(
                "--golden {} is the output -o {}: writing the output would replace the golden \
                 it is compared with (give another -o, or --update-golden to replace it)",
                golden.display(),
                out.display()
            )));
        }
        Ok(())
    }

    /// After the command wrote `output`: compares it with the golden (or writes the golden),
    /// folding the verdict into the command's `outcome`.
    pub fn finish(&self, output: Option<&Path>, outcome: Outcome) -> Result<Outcome> {
        let Some(golden) = &self.golden else {
            return Ok(outcome);
        };
        let out = output.context("--golden needs -o OUT.png")?;
        if self.update_golden {
            if let Some(dir) = golden.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
            replace_with_copy(out, golden).with_context(|| {
                format!(
                    "cannot write golden {} from {}",
                    golden.display(),
                    out.display()
                )
            })?;
            outln!("golden {} updated from {}", golden.display(), out.display())?;
            return Ok(outcome);
        }
        let load = |p: &Path| -> Result<(Field, u32)> {
            let img = crate::texture::open_image(p)
                .with_context(|| format!("golden comparison: {}", p.display()))?;
            Ok((Field::from_image(&img), image_bits(&img)))
        };
        let (g, gbits) = load(golden)?;
        let (o, obits) = load(out)?;
        let tol = parse_tolerance_bits(&self.tolerance, gbits.max(obits)).map_err(usage)?;
        let what = format!("{} vs golden {}", out.display(), golden.display());
        let cmp = compare(&what, &o, &g, &tol)?;
        outln!("{cmp}")?;
        if cmp.passed {
            return Ok(outcome);
        }
        let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
        let mask = out.with_file_name(format!("{stem}-mask.png"));
        let heat = out.with_file_name(format!("{stem}-heatmap.png"));
        crate::texture::save_image(&mask_image(&cmp), &mask)?;
        crate::texture::save_image(&heatmap_image(&cmp), &heat)?;
        outln!("differences: {} and {}", mask.display(), heat.display())?;
        Ok(Outcome::Failure)
    }
}

/// Whether `a` and `b` name the same file (existing or not: then by their folders and names).
fn same_file(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let dir = match p.parent().filter(|d| !d.as_os_str().is_empty()) {
            Some(d) => d.canonicalize().ok()?,
            None => std::env::current_dir().ok()?,
        };
        Some(dir.join(p.file_name()?))
    };
    match (resolve(a), resolve(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Copies `from` over `to` through a temporary file beside `to`, renamed into place: `to` is
/// never left truncated, and `from == to` leaves it as it is (`std::fs::copy` onto itself
/// truncates it to nothing).
fn replace_with_copy(from: &Path, to: &Path) -> std::io::Result<()> {
    let name = to
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let tmp = to.with_file_name(format!(".{name}.texmap-{}.tmp", std::process::id()));
    let copied = std::fs::copy(from, &tmp).and_then(|_| std::fs::rename(&tmp, to));
    if copied.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    copied.map(|_| ())
}
