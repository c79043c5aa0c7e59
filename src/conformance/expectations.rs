//! A baseline of known failures, flakes and skips, in deqp-runner's spirit: one rule a line,
//! `PATTERN fail|flake|skip  # reason`. The first rule whose pattern matches a case name decides.

use std::path::Path;

use crate::cases::glob_full;

/// What a baseline rule says of the cases it matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Expect {
    /// Known to fail: a failure does not fail the run; a pass is an unexpected pass.
    Fail,
    /// Known to be flaky: retried, passes if any try passes.
    Flake,
    /// Not run at all.
    Skip,
}

/// One line of an expectations file.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Rule {
    /// A glob over the whole case name (`*` matches any run of characters).
    pub pattern: String,
    /// What the rule expects.
    pub expect: Expect,
    /// The text after `#`, if any.
    pub reason: String,
    /// 1-based line in its file.
    pub line: usize,
}

/// A parsed expectations file.
#[derive(Debug, Clone, Default)]
pub struct Expectations {
    /// The rules in file order.
    pub rules: Vec<Rule>,
}

/// A malformed expectations file.
#[derive(Debug, thiserror::Error)]
pub enum ExpectationsError {
    /// The file could not be read.
    #[error("cannot read expectations file {path}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not `PATTERN fail|flake|skip [# reason]`.
    #[error("{path}:{line}: {message} (expected `PATTERN fail|flake|skip  # reason`)")]
    Line {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
}

impl Expectations {
    /// Reads and parses `path`.
    pub fn load(path: &Path) -> Result<Self, ExpectationsError> {
        let text = std::fs::read_to_string(path).map_err(|source| ExpectationsError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the text of an expectations file; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ExpectationsError> {
        let mut rules = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let (body, reason) = match raw.split_once('#') {
                Some((b, r)) => (b, r.trim().to_string()),
                None => (raw, String::new()),
            };
            let words: Vec<&str> = body.split_whitespace().collect();
            let err = |message: String| ExpectationsError::Line {
                path: origin.to_string(),
                line,
                message,
            };
            let (pattern, kind) = match words.as_slice() {
                [] => continue,
                [p, k] => (p, k),
                [p] => return Err(err(format!("pattern {p:?} has no expectation"))),
                _ => return Err(err(format!("{} words before the comment", words.len()))),
            };
            let expect = match kind.to_ascii_lowercase().as_str() {
                "fail" => Expect::Fail,
                "flake" => Expect::Flake,
                "skip" => Expect::Skip,
                other => return Err(err(format!("unknown expectation {other:?}"))),
            };
            rules.push(Rule {
                pattern: pattern.to_string(),
                expect,
                reason,
                line,
            });
        }
        Ok(Self { rules })
    }

    /// The first rule matching `case`, if any.
    pub fn rule_for(&self, case: &str) -> Option<&Rule> {
        self.rules.iter().find(|r| glob_full(&r.pattern, case))
    }

    /// The rules whose pattern matches none of `names` (a misspelt or stale rule, which
    /// would otherwise expect nothing without a word).
    pub fn unmatched<'a>(&'a self, names: &[&str]) -> Vec<&'a Rule> {
        self.rules
            .iter()
            .filter(|r| !names.iter().any(|n| glob_full(&r.pattern, n)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rules_comments_and_blank_lines() {
        let e = Expectations::parse(
            "# a baseline\n\nsample2d/*bicubic* fail  # driver bug 123\nnoise/* flake\nvolume/x skip #slow\n",
            "t",
        )
        .unwrap();
        assert_eq!(e.rules.len(), 3);
        assert_eq!(e.rules[0].expect, Expect::Fail);
        assert_eq!(e.rules[0].reason, "driver bug 123");
        assert_eq!(e.rules[0].line, 3);
        assert_eq!(e.rule_for("noise/fbm").unwrap().expect, Expect::Flake);
        assert_eq!(e.rule_for("sample2d/a/bicubic/b").unwrap().line, 3);
        // Patterns match the whole name, not a part of it.
        assert!(e.rule_for("volume/xy").is_none());
        assert!(e.rule_for("other/noise/fbm").is_none());
    }

    #[test]
    fn rules_that_match_no_case_are_found() {
        let e = Expectations::parse("noise/* fail\nnoize/* skip\nnoise/fbm flake\n", "t").unwrap();
        let lines: Vec<usize> = e
            .unmatched(&["noise/fbm", "mip/1x1/r8"])
            .iter()
            .map(|r| r.line)
            .collect();
        // A shadowed rule still matches a case; only the misspelt one is unmatched.
        assert_eq!(lines, vec![2]);
    }

    #[test]
    fn a_malformed_line_is_named() {
        for bad in ["a/b", "a/b failed", "a b c"] {
            let e = Expectations::parse(&format!("ok/* skip\n{bad}\n"), "base.txt").unwrap_err();
            assert!(e.to_string().starts_with("base.txt:2:"), "{e}");
        }
    }
}
