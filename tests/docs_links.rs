//! The README is a door into `docs/`, and the pages link to each other, to the schemas, the
//! scenarios and the sources. A page that moves, a file that is renamed or a heading that is
//! reworded breaks those links silently on a reader's screen; this test makes it break here
//! instead. It reads `README.md` and every `docs/*.md`, and checks that every relative link or
//! image names a file or directory that exists, and that every `#fragment` into a markdown file
//! names one of its headings (GitHub's anchors).

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

/// A link as written in a markdown file: its line (1-based, for the failure message) and its
/// target, fragment included.
#[derive(Debug, PartialEq)]
struct Link {
    line: usize,
    target: String,
}

/// The repository's root, where `README.md` and `docs/` are, wherever the test runs from.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path as a failure message shows it: relative to the repository, as the links are written.
fn shown(path: &Path) -> String {
    path.strip_prefix(root()).unwrap_or(path).display().to_string()
}

/// The files whose links are checked: the README and the pages of `docs/`, sorted so that the
/// failures come in the same order on every machine.
fn markdown_files(root: &Path) -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = fs::read_dir(root.join("docs"))
        .expect("docs/ is readable")
        .map(|entry| entry.expect("a docs/ entry is readable").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "md"))
        .collect();
    pages.sort();
    let mut files = vec![root.join("README.md")];
    files.extend(pages);
    files
}

/// Whether a line opens or closes a fenced code block: what is inside one is a command or an
/// output, whose brackets and `#` are not links or headings.
fn is_fence(line: &str) -> bool {
    let trimmed = line.trim_start();
    trimmed.starts_with("```") || trimmed.starts_with("~~~")
}

/// The lines of a markdown text outside fenced code blocks, with their 1-based numbers.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut in_fence = false;
    let mut lines = Vec::new();
    for (index, line) in text.lines().enumerate() {
        if is_fence(line) {
            in_fence = !in_fence;
        } else if !in_fence {
            lines.push((index + 1, line));
        }
    }
    lines
}

/// A line with its inline code spans removed: a command such as `sweep [--json](x)` in
/// backticks is shown, not followed.
fn without_code_spans(line: &str) -> String {
    line.split('`').step_by(2).collect::<Vec<_>>().join("")
}

/// The target of a link whose `(` has just been read: up to the matching `)`, without the
/// angle brackets or the title a link may carry.
fn target_after(rest: &str) -> Option<String> {
    let mut depth = 0usize;
    for (index, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' if depth == 0 => {
                let inner = rest[..index].trim();
                let target = match inner.strip_prefix('<') {
                    Some(bracketed) => bracketed.split('>').next().unwrap_or(""),
                    None => inner.split_whitespace().next().unwrap_or(""),
                };
                return Some(target.to_string());
            }
            ')' => depth -= 1,
            _ => {}
        }
    }
    None
}

/// The targets of the links and images of one line: every `](` outside code opens one, since
/// prose has no other use for a closing bracket followed by a parenthesis.
fn line_targets(line: &str) -> Vec<String> {
    let prose = without_code_spans(line);
    prose.match_indices("](").filter_map(|(index, _)| target_after(&prose[index + 2..])).collect()
}

/// Every link and image of a markdown text, outside code.
fn links(text: &str) -> Vec<Link> {
    prose_lines(text)
        .into_iter()
        .flat_map(|(line, content)| {
            line_targets(content).into_iter().map(move |target| Link { line, target })
        })
        .collect()
}

/// Whether a target is this repository's to check: web and mail addresses are someone else's.
fn is_external(target: &str) -> bool {
    ["http:", "https:", "mailto:"].iter().any(|scheme| target.starts_with(scheme))
}

/// GitHub's anchor for a heading: lower case, spaces to `-`, punctuation other than `-` and
/// `_` dropped (so backticks, colons and commas vanish, letters such as μ stay).
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The text of an ATX heading (`## Title`), or None for any other line.
fn heading_text(line: &str) -> Option<&str> {
    let hashes = line.len() - line.trim_start_matches('#').len();
    let rest = &line[hashes..];
    if (1..=6).contains(&hashes) && rest.starts_with(' ') {
        Some(rest.trim().trim_end_matches('#').trim_end())
    } else {
        None
    }
}

/// The anchors of a markdown text, as GitHub makes them: a heading that repeats an earlier
/// one's anchor gets `-1`, `-2`, … after it.
fn anchors(text: &str) -> HashSet<String> {
    let mut seen = HashSet::new();
    for (_, line) in prose_lines(text) {
        if let Some(heading) = heading_text(line) {
            let base = slug(heading);
            let mut anchor = base.clone();
            let mut repeat = 0;
            while seen.contains(&anchor) {
                repeat += 1;
                anchor = format!("{base}-{repeat}");
            }
            seen.insert(anchor);
        }
    }
    seen
}

/// What is wrong with one link of `file` (whose text is `text`), if anything: a path that does
/// not exist, or a fragment that is not a heading of the markdown file it points into.
fn problem(file: &Path, text: &str, target: &str) -> Option<String> {
    let (path, fragment) = target.split_once('#').unwrap_or((target, ""));
    let resolved = if path.is_empty() {
        file.to_path_buf()
    } else {
        file.parent().expect("a markdown file has a directory").join(path)
    };
    if !path.is_empty() && !resolved.exists() {
        return Some(format!("{} does not exist", shown(&resolved)));
    }
    if fragment.is_empty() || resolved.extension().is_none_or(|ext| ext != "md") {
        return None;
    }
    let linked = if path.is_empty() {
        text.to_string()
    } else {
        fs::read_to_string(&resolved).expect("a linked markdown file is readable")
    };
    if anchors(&linked).contains(fragment) {
        None
    } else {
        Some(format!("{} has no heading with the anchor #{fragment}", shown(&resolved)))
    }
}

/// Every broken link of one markdown file, each named by file, line and target, so that a
/// failure says where to look.
fn broken_links(file: &Path, text: &str) -> Vec<String> {
    links(text)
        .into_iter()
        .filter(|link| !is_external(&link.target))
        .filter_map(|link| {
            problem(file, text, &link.target)
                .map(|why| format!("{}:{}: ({}): {why}", shown(file), link.line, link.target))
        })
        .collect()
}

#[test]
fn every_relative_link_of_the_readme_and_docs_resolves() {
    let mut broken = Vec::new();
    for file in markdown_files(&root()) {
        let text = fs::read_to_string(&file).expect("a markdown file is readable");
        broken.extend(broken_links(&file, &text));
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_readme_links_to_every_page_of_docs() {
    let root = root();
    let readme = fs::read_to_string(root.join("README.md")).expect("README.md is readable");
    let targets: Vec<String> = links(&readme).into_iter().map(|link| link.target).collect();
    for page in markdown_files(&root).into_iter().skip(1) {
        let name = format!("docs/{}", page.file_name().unwrap().to_string_lossy());
        assert!(
            targets.iter().any(|target| target.split('#').next() == Some(name.as_str())),
            "README.md does not link to {name}"
        );
    }
}

#[test]
fn a_missing_file_and_a_missing_heading_are_reported_with_their_line() {
    let text = "# Title\n\
                [fine](Cargo.toml) and [here](#title)\n\
                [gone](docs/no-such-page.md)\n\
                ```\n[in a fence](nowhere.md)\n```\n\
                `[in code](nowhere.md)` ![alt](#no-such-heading)\n\
                [web](https://example.org/missing)\n";
    let file = root().join("README.md");
    let broken = broken_links(&file, text);
    assert_eq!(broken.len(), 2, "{broken:?}");
    assert!(broken[0].contains(":3: (docs/no-such-page.md)"), "{}", broken[0]);
    assert!(broken[1].contains(":7: (#no-such-heading)"), "{}", broken[1]);
}

#[test]
fn anchors_follow_githubs_slugs() {
    assert_eq!(
        slug("Table II: before and after the drift, unadapted"),
        "table-ii-before-and-after-the-drift-unadapted"
    );
    assert_eq!(slug("`lifelong sweep`, μ and N"), "lifelong-sweep-μ-and-n");
    let repeated = anchors("## Notes\n## Notes\n```\n# not a heading\n```\n#nor this\n");
    let expected: HashSet<String> = ["notes", "notes-1"].map(String::from).into();
    assert_eq!(repeated, expected);
}

#[test]
fn link_targets_lose_titles_and_angle_brackets_and_keep_parentheses() {
    let found = links("see [a](a.md \"A\"), [b](<b c.md>) and [c](f(x).md)");
    let targets: Vec<&str> = found.iter().map(|link| link.target.as_str()).collect();
    assert_eq!(targets, ["a.md", "b c.md", "f(x).md"]);
}
