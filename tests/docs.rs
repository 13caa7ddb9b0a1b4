//! The documentation as a newcomer meets it: every relative link and anchor of README.md and
//! docs/*.md resolves, the README stays a guide (under 300 lines, the run and test commands
//! first), and every command of its quick start and of "Your own vehicle" runs, as written, in a
//! scratch copy of the repository's `python/`, `examples/` and `scenarios/`.

mod common;

use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// README.md and every Markdown file under docs/ (and CONTRIBUTING.md, CHANGELOG.md, the Python
/// package's README), relative to the repository.
fn documents() -> Vec<PathBuf> {
    let repo = Path::new(REPO);
    let mut files: Vec<PathBuf> = [
        "README.md",
        "CONTRIBUTING.md",
        "CHANGELOG.md",
        "python/README.md",
    ]
    .iter()
    .map(|f| repo.join(f))
    .filter(|p| p.is_file())
    .collect();
    let mut docs: Vec<PathBuf> = std::fs::read_dir(repo.join("docs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// The text of a Markdown file outside fenced code blocks and inline code spans (which hold
/// brackets that are no links), line by line with the line numbers.
fn prose_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // drop inline code spans
        let mut prose = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                prose.push(c);
            }
        }
        out.push((i + 1, prose));
    }
    out
}

/// GitHub's anchor of a heading: lower case, every character but letters, digits, spaces,
/// hyphens and underscores dropped, spaces to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown file: one per heading, the n-th repeat of a slug suffixed `-n`.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let heading = line.trim_start_matches('#');
        if !heading.starts_with(' ') {
            continue;
        }
        let base = slug(&heading.replace('`', ""));
        let n = seen.entry(base.clone()).or_insert(0);
        out.push(if *n == 0 {
            base.clone()
        } else {
            format!("{base}-{n}")
        });
        *n += 1;
    }
    out
}

/// The targets of the inline links `[text](target)` and images `![alt](target)` of a line.
fn link_targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        let Some(end) = after.find(')') else { break };
        let target = after[..end].split_whitespace().next().unwrap_or("");
        out.push(target.to_string());
        rest = &after[end..];
    }
    out
}

#[test]
fn every_relative_link_and_anchor_of_the_readme_and_the_docs_resolves() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for file in documents() {
        let text = std::fs::read_to_string(&file).unwrap();
        let dir = file.parent().unwrap();
        for (line_no, line) in prose_lines(&text) {
            for target in link_targets(&line) {
                if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                checked += 1;
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let resolved = if path.is_empty() {
                    file.clone()
                } else {
                    dir.join(path)
                };
                let at = format!("{}:{line_no}: ({target})", file.display());
                if !resolved.exists() {
                    broken.push(format!("{at}: no such file {}", resolved.display()));
                    continue;
                }
                if let Some(anchor) = anchor {
                    if resolved.extension().is_some_and(|x| x == "md") {
                        let there = std::fs::read_to_string(&resolved).unwrap();
                        if !anchors(&there).iter().any(|a| a == anchor) {
                            broken.push(format!(
                                "{at}: no heading #{anchor} in {}",
                                resolved.display()
                            ));
                        }
                    }
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(
        checked > 20,
        "only {checked} relative links found: is the parser blind?"
    );
}

#[test]
fn the_anchor_rules_are_githubs() {
    assert_eq!(
        slug("Reproducing Table 2 (paper-sim)"),
        "reproducing-table-2-paper-sim"
    );
    assert_eq!(
        slug("Your own vehicle: write, run, check"),
        "your-own-vehicle-write-run-check"
    );
    assert_eq!(
        anchors("# A\n```\n# not a heading\n```\n## A\n### B_c\n"),
        ["a", "a-1", "b_c"]
    );
    assert_eq!(
        link_targets("see [x](docs/cli.md#exit-status) and ![f](docs/img/run.png \"t\")"),
        ["docs/cli.md#exit-status", "docs/img/run.png"]
    );
}

/// The README's lines, and the section `## Quick start`'s `sh` blocks' command lines.
fn readme() -> String {
    std::fs::read_to_string(Path::new(REPO).join("README.md")).unwrap()
}

#[test]
fn the_readme_is_a_guide_under_300_lines_that_starts_with_the_run_and_test_commands() {
    let text = readme();
    let lines = text.lines().count();
    assert!(
        lines < 300,
        "README.md has {lines} lines (a guide has under 300)"
    );
    // the first two code blocks are the run and the test commands
    let blocks: Vec<&str> = text.split("```").skip(1).step_by(2).take(2).collect();
    assert_eq!(blocks.len(), 2, "README.md has fewer than two code blocks");
    assert!(
        blocks[0].contains("cargo run --release -- run"),
        "the first block is not the run command: {}",
        blocks[0]
    );
    let ci = std::fs::read_to_string(Path::new(REPO).join(".ci/run")).unwrap();
    let test = blocks[1]
        .lines()
        .find(|l| l.trim_start().starts_with("cargo test"))
        .unwrap_or_else(|| panic!("the second block is not the test command: {}", blocks[1]))
        .trim();
    assert!(
        ci.contains(test),
        ".ci/run does not run the README's test command `{test}`"
    );
}

/// Every line of the `sh` blocks of the README's section `## HEADING`, in order.
fn section_commands(heading: &str) -> Vec<String> {
    let text = readme();
    let start = text
        .find(&format!("\n## {heading}\n"))
        .unwrap_or_else(|| panic!("README.md has a `## {heading}` section"));
    let section = &text[start + 1..];
    let section = match section[3..].find("\n## ") {
        Some(end) => &section[..end + 3],
        None => section,
    };
    let mut commands = Vec::new();
    let mut in_sh = false;
    for line in section.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && (t == "```sh" || t == "```bash" || t == "```shell");
            continue;
        }
        if in_sh && !t.is_empty() && !t.starts_with('#') {
            commands.push(t.to_string());
        }
    }
    commands
}

/// The quick start and then `## Your own vehicle` (write, run, check, sweep) as a newcomer
/// follows them: every command line runs and exits 0, in one scratch directory (the repository's `python/`, `examples/` and `scenarios/` copied in), with
/// the built `platoon` first on PATH. A line that is none of the kinds known here fails the
/// test, so that a new step of the quick start cannot go untested.
#[test]
fn every_command_of_the_quick_start_and_of_your_own_vehicle_runs() {
    let quick_start = section_commands("Quick start");
    assert!(
        quick_start
            .iter()
            .filter(|c| c.starts_with("platoon "))
            .count()
            >= 5,
        "the quick start has fewer than 5 platoon commands: {quick_start:?}"
    );
    let own_vehicle = section_commands("Your own vehicle");
    for step in [
        "platoon run --agent",
        "platoon check-agent",
        "platoon sweep --agent",
    ] {
        assert!(
            own_vehicle.iter().any(|c| c.starts_with(step)),
            "`## Your own vehicle` has no `{step}`: {own_vehicle:?}"
        );
    }
    let commands: Vec<String> = quick_start.into_iter().chain(own_vehicle).collect();
    let dir = TempDir::new("quick-start");
    for part in ["python", "examples", "scenarios"] {
        run_checked(
            Command::new("cp")
                .arg("-r")
                .arg(Path::new(REPO).join(part))
                .arg(&dir.0),
        );
    }
    let bin = Path::new(env!("CARGO_BIN_EXE_platoon")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for c in &commands {
        let known = [
            "platoon ",
            "python3 ",
            ".venv/bin/",
            "export PATH=",
            "cargo build",
            "cargo run",
        ]
        .iter()
        .any(|k| c.starts_with(k));
        assert!(
            known,
            "a README line this test does not know how to run: `{c}`"
        );
        if c.starts_with("export PATH=") || c.starts_with("cargo ") {
            // PATH is set as that line would set it; the build is the one under test
            continue;
        }
        let started = std::time::Instant::now();
        let log = dir.path("quick-start-stderr.txt");
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(c)
            .current_dir(&dir.0)
            .env("PATH", &path)
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        let status = wait_with_timeout(&mut child, HANG_GUARD);
        let err = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(
            status.success(),
            "README command `{c}` failed ({status}, after {:.1} s):\n{err}",
            started.elapsed().as_secs_f64()
        );
    }
}
