//! The README and `docs/` as a reader uses them: every picture and page they link to is in the
//! tree, and every row of the status table says where its part stands in the words the README
//! promises ("works", "partial", "not yet").

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The markdown pages a reader is sent to: the README and every page of `docs/`.
fn pages() -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .map(|p| p.strip_prefix(root()).expect("inside the tree").to_path_buf())
        .collect();
    docs.sort();
    out.extend(docs);
    out
}

/// The targets of a page's markdown links and images, `](target)`, that point into the tree
/// (not a web address, not an anchor on the same page).
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split('#').next().unwrap_or("").trim();
        if !target.is_empty() && !target.contains("://") {
            out.push(target.to_string());
        }
        rest = &rest[end..];
    }
    out
}

/// Paths under `docs/` named in code spans, as the pages cite pictures (`docs/real/rim.png`).
fn cited_docs_files(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|span| span.starts_with("docs/") && !span.contains(' ') && !span.contains('*') && span.contains('.'))
        .map(str::to_string)
        .collect()
}

#[test]
fn every_page_and_picture_the_docs_link_to_is_in_the_tree() {
    let mut missing = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = read(page.to_str().expect("utf-8 path"));
        let dir = root().join(page.parent().unwrap_or(Path::new("")));
        for target in link_targets(&text) {
            checked += 1;
            if !dir.join(&target).exists() {
                missing.push(format!("{}: link to {target}", page.display()));
            }
        }
        for cited in cited_docs_files(&text) {
            checked += 1;
            if !root().join(&cited).exists() {
                missing.push(format!("{}: cites {cited}", page.display()));
            }
        }
    }
    assert!(checked > 40, "only {checked} links found: the parser no longer reads the pages");
    assert!(missing.is_empty(), "missing:\n{}", missing.join("\n"));
}

#[test]
fn every_status_row_says_works_partial_or_not_yet() {
    let readme = read("README.md");
    let table = readme.split("## Status").nth(1).expect("a Status section").split("\n## ").next().expect("its text");
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with('|') && !l.starts_with("| part") && !l.starts_with("|---")).collect();
    assert!(rows.len() >= 15, "status rows: {}", rows.len());
    for row in rows {
        let state = row.trim_matches('|').splitn(2, " | ").nth(1).unwrap_or_else(|| panic!("no state: {row}")).trim();
        assert!(
            ["works", "partial", "not yet"].iter().any(|w| state.starts_with(w)),
            "a status row must start with works, partial or not yet: {row}"
        );
    }
}

#[test]
fn the_link_parser_reads_links_and_cited_files() {
    let text = "see ![](docs/real/a.png) and [the format](docs/format.md#v4), not [web](https://x.org), and `docs/real/b.png` but not `docs/real/*-turns.png`";
    assert_eq!(link_targets(text), ["docs/real/a.png", "docs/format.md"]);
    assert_eq!(cited_docs_files(text), ["docs/real/b.png"]);
}
