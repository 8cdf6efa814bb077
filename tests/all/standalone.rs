//! The repository stands alone (issue 19): no comment, doc, tooltip or test cites the
//! restated specification the repository does not hold, and every `docs/method.md §n` (or
//! `docs/method.md section n`) cited anywhere in the tree names a section that
//! docs/method.md has; likewise for the other docs with numbered sections
//! (docs/validation.md, docs/identify.md).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use cmdshape_tests::ROOT;

/// What a reader who clones the project reads: the trees and files a citation can sit in.
const SCANNED: [&str; 12] = [
    "src",
    "tests",
    "docs",
    "static",
    "templates",
    "benches",
    "scripts",
    "README.md",
    "build.rs",
    "Cargo.toml",
    "Dockerfile",
    "package.json",
];

/// The word the old citations used, built from pieces so that this file does not hold it.
fn stray_word() -> String {
    ["SP", "EC"].concat()
}

/// Every text file under `path` (a file or a directory), skipping dot entries.
fn files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_file() {
        out.push(path.to_path_buf());
        return;
    }
    let Ok(entries) = fs::read_dir(path) else {
        return;
    };
    for entry in entries.flatten() {
        let p = entry.path();
        if p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with('.') || n == "node_modules")
        {
            continue;
        }
        files(&p, out);
    }
}

fn tree() -> Vec<(String, String)> {
    let mut paths = Vec::new();
    for name in SCANNED {
        files(&Path::new(ROOT).join(name), &mut paths);
    }
    paths.sort();
    paths
        .into_iter()
        .filter_map(|p| {
            let text = String::from_utf8(fs::read(&p).ok()?).ok()?;
            let rel = p.strip_prefix(ROOT).unwrap().display().to_string();
            Some((rel, text))
        })
        .collect()
}

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Byte offsets of `word` standing alone (no letter, digit or `_` on either side).
fn word_hits(text: &str, word: &str) -> Vec<usize> {
    text.match_indices(word)
        .filter(|&(i, _)| {
            let before = text[..i].chars().next_back();
            let after = text[i + word.len()..].chars().next();
            !before.is_some_and(is_word) && !after.is_some_and(is_word)
        })
        .map(|(i, _)| i)
        .collect()
}

/// A section number (`4`, `2.5`) at the start of `s`, and the rest; a sentence's full stop
/// after it is not part of it.
fn section_number(s: &str) -> Option<(String, &str)> {
    let mut end = 0;
    let bytes = s.as_bytes();
    while end < bytes.len()
        && (bytes[end].is_ascii_digit()
            || (bytes[end] == b'.'
                && end > 0
                && bytes.get(end + 1).is_some_and(u8::is_ascii_digit)))
    {
        end += 1;
    }
    (end > 0).then(|| (s[..end].to_string(), &s[end..]))
}

/// The sections of `doc` cited right after each mention of it in `text`: `§4.2`, lists and
/// ranges (`§1.1, §1.2`, `§2.4–§2.6`, `§1–§3`), and `section 4` / `sections 1-3`.
fn cited_sections(text: &str, doc: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, m) in text.match_indices(doc) {
        let mut rest = &text[i + m.len()..];
        rest = rest.trim_start_matches(' ');
        if let Some(r) = rest
            .strip_prefix("sections ")
            .or_else(|| rest.strip_prefix("section "))
        {
            let mut r = r;
            while let Some((n, after)) = section_number(r) {
                out.push(n);
                match after.strip_prefix('-').or_else(|| after.strip_prefix('–')) {
                    Some(next) => r = next,
                    None => break,
                }
            }
            continue;
        }
        while let Some(r) = rest.strip_prefix('§') {
            let Some((n, after)) = section_number(r) else {
                break;
            };
            out.push(n);
            let after = after.trim_start_matches([',', '–', '-', ' ']);
            let after = after.strip_prefix("and ").unwrap_or(after);
            rest = after;
        }
    }
    out
}

/// The numbered headings of a doc: `## 2. Title` gives `2`, `### 2.5 Title` `2.5`.
fn doc_sections(doc: &str) -> BTreeSet<String> {
    doc.lines()
        .filter_map(|l| l.strip_prefix('#'))
        .filter_map(|l| section_number(l.trim_start_matches('#').trim_start()))
        .map(|(n, _)| n)
        .collect()
}

#[test]
fn the_matchers_find_what_they_look_for() {
    let w = stray_word();
    assert_eq!(word_hits(&format!("see {w} §2."), &w), vec![4]);
    assert_eq!(word_hits(&format!("({w} 4's)"), &w), vec![1]);
    assert!(word_hits(&format!("{w}TRUM_SERIES {w}_X X{w} {w}2"), &w).is_empty());
    let m = "docs/method.md";
    assert_eq!(
        cited_sections(
            "docs/method.md §2.4–§2.6, §9 and docs/method.md §1–§3. docs/method.md §4.",
            m
        ),
        ["2.4", "2.6", "9", "1", "3", "4"]
    );
    assert_eq!(
        cited_sections(
            "(docs/method.md §1.1, §1.2, and §5; thesis §4.2) docs/method.md §7's",
            m
        ),
        ["1.1", "1.2", "5", "7"]
    );
    assert_eq!(
        cited_sections(
            "docs/method.md section 4; see docs/method.md sections 1-3 and §8",
            m
        ),
        ["4", "1", "3"]
    );
    assert_eq!(
        cited_sections(
            "docs/validation.md §2, docs/method.md §5",
            "docs/validation.md"
        ),
        ["2"]
    );
    assert_eq!(
        doc_sections("# Title\n## 1. One\n### 1.2 Sub\ntext 3. no\n## Not numbered\n"),
        BTreeSet::from(["1".to_string(), "1.2".to_string()])
    );
}

#[test]
fn no_file_cites_a_specification_outside_the_repository() {
    let word = stray_word();
    let mut stray = Vec::new();
    let tree = tree();
    assert!(tree.len() > 100, "scanned only {} files", tree.len());
    for (path, text) in &tree {
        for i in word_hits(text, &word) {
            let line = text[..i].matches('\n').count() + 1;
            stray.push(format!("{path}:{line}"));
        }
    }
    assert!(
        stray.is_empty(),
        "cite docs/method.md or the thesis instead: {stray:?}"
    );
}

#[test]
fn every_cited_section_exists() {
    let read = |doc: &str| fs::read_to_string(Path::new(ROOT).join(doc)).unwrap();
    let method = doc_sections(&read("docs/method.md"));
    for n in [
        "1", "1.1", "1.2", "2", "3", "4", "4.1", "4.2", "4.3", "5", "6", "7",
    ] {
        assert!(method.contains(n), "docs/method.md has no §{n}: {method:?}");
    }
    let tree = tree();
    let mut docs: Vec<(String, BTreeSet<String>)> = tree
        .iter()
        .filter(|(path, _)| path.starts_with("docs/") && path.ends_with(".md"))
        .map(|(path, text)| (path.clone(), doc_sections(text)))
        .filter(|(_, sections)| !sections.is_empty())
        .collect();
    docs.sort();
    assert!(
        docs.iter().any(|(d, _)| d == "docs/validation.md"),
        "{docs:?}"
    );
    let mut missing = Vec::new();
    for (doc, sections) in &docs {
        let mut cited = 0;
        for (path, text) in &tree {
            for n in cited_sections(text, doc) {
                cited += 1;
                if !sections.contains(&n) {
                    missing.push(format!("{path}: {doc} §{n}"));
                }
            }
        }
        if doc == "docs/method.md" {
            assert!(
                cited > 100,
                "only {cited} citations of docs/method.md found"
            );
        }
    }
    assert!(
        missing.is_empty(),
        "cited sections that do not exist: {missing:?}"
    );
}
