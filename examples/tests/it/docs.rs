//! The documentation cannot rot: every command of `README.md` and `docs/guide.md` runs,
//! the output the README shows is what the command prints, every relative link and
//! anchor resolves, the README stays short, and each `--help` fits a terminal.
//!
//! A ```` ```sh ```` block is run line by line (a `\` continues a line, `#` starts a
//! comment), in order, in one scratch directory per document that links the repository's
//! `twelve-pos/` and `examples/`, with `accel-cal` on the `PATH`; `cargo run --release
//! --example NAME --` runs the example as `cargo test` built it. `cargo install` and
//! `cargo test` lines are what `.ci/run` itself runs, so they are not run again here. A
//! ```` ```text ```` block right after a `sh` block is the output of its last command:
//! each of its lines must be a line of what the command printed (standard output and
//! error together). Other `text` blocks are synopses and are not run.

use std::{
    path::{Path, PathBuf},
    process::Command,
};

/// The repository's root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A fenced block: its language, its lines, and the 1-based line of its opening fence.
struct Block {
    lang: String,
    lines: Vec<String>,
    line: usize,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (k, l) in text.lines().enumerate() {
        if let Some(rest) = l.strip_prefix("```") {
            match open.take() {
                Some(b) => out.push(b),
                None => {
                    open = Some(Block {
                        lang: rest.trim().to_string(),
                        lines: Vec::new(),
                        line: k + 1,
                    })
                }
            }
        } else if let Some(b) = open.as_mut() {
            b.lines.push(l.to_string());
        }
    }
    out
}

/// A `sh` block's commands: continuation lines joined, comments and blank lines left out.
fn commands(block: &Block) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for l in &block.lines {
        let l = l.trim();
        if current.is_empty() && (l.is_empty() || l.starts_with('#')) {
            continue;
        }
        match l.strip_suffix('\\') {
            Some(head) => {
                current.push_str(head);
                current.push(' ');
            }
            None => {
                current.push_str(l);
                out.push(std::mem::take(&mut current));
            }
        }
    }
    out
}

/// Where `cargo test` put the package's example programs.
fn examples_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().join("examples")
}

/// The shell line that runs `cmd` as the docs mean it, or `None` for a line CI runs.
fn runnable(cmd: &str) -> Option<String> {
    if cmd.starts_with("cargo install ") || cmd.starts_with("cargo test ") {
        return None;
    }
    if let Some(rest) = cmd.strip_prefix("cargo run --release --example ") {
        let (name, args) = rest.split_once(' ').unwrap_or((rest, ""));
        let args = args.strip_prefix("--").unwrap_or(args);
        let bin = examples_dir().join(name);
        assert!(bin.exists(), "{} not built by cargo test", bin.display());
        return Some(format!("'{}' {args}", bin.display()));
    }
    Some(cmd.to_string())
}

/// Runs every command of the document at `rel` (relative to the root).
fn run_document(rel: &str) {
    let text = std::fs::read_to_string(root().join(rel)).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("docs")
        .join(rel.replace('/', "_"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for link in ["twelve-pos", "examples"] {
        std::os::unix::fs::symlink(root().join(link), dir.join(link)).unwrap();
    }
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_accel-cal")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let all = blocks(&text);
    let mut ran = 0;
    for (k, block) in all.iter().enumerate() {
        if block.lang != "sh" {
            continue;
        }
        let cmds = commands(block);
        let expected = all
            .get(k + 1)
            .filter(|next| next.lang == "text" && follows(&text, block, next));
        for (c, cmd) in cmds.iter().enumerate() {
            let Some(line) = runnable(cmd) else { continue };
            let out = Command::new("sh")
                .arg("-c")
                .arg(&line)
                .current_dir(&dir)
                .env("PATH", &path)
                .output()
                .unwrap();
            let printed = format!(
                "{}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(
                out.status.success(),
                "{rel}:{}: `{cmd}` failed ({}):\n{printed}",
                block.line,
                out.status
            );
            ran += 1;
            if let (Some(exp), true) = (expected, c + 1 == cmds.len()) {
                let lines: Vec<&str> = printed.lines().map(str::trim_end).collect();
                for want in exp.lines.iter().map(|l| l.trim_end()) {
                    assert!(
                        lines.contains(&want),
                        "{rel}:{}: `{cmd}` does not print the documented line\n  {want}\nit printed:\n{printed}",
                        exp.line
                    );
                }
            }
        }
    }
    assert!(ran > 0, "{rel}: no command ran");
}

/// Whether `next` is the block right after `block` (only blank lines between them).
fn follows(text: &str, block: &Block, next: &Block) -> bool {
    let end = block.line + block.lines.len() + 1;
    text.lines()
        .skip(end)
        .take(next.line - end - 1)
        .all(|l| l.trim().is_empty())
}

#[test]
fn the_readme_commands_run_and_print_what_it_shows() {
    run_document("README.md");
}

#[test]
fn the_guide_commands_run() {
    run_document("docs/guide.md");
}

#[test]
fn the_readme_is_short() {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let n = text.lines().count();
    assert!(
        n <= 200,
        "README.md has {n} lines; the rest belongs in docs/"
    );
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped,
/// spaces as `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(text: &str) -> Vec<String> {
    let mut inside = false;
    let mut out = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            inside = !inside;
        } else if !inside && l.starts_with('#') {
            out.push(slug(l.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn every_relative_link_and_anchor_resolves() {
    let mut docs = vec![
        "README.md".to_string(),
        "CONTRIBUTING.md".to_string(),
        "CHANGELOG.md".to_string(),
    ];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            docs.push(format!("docs/{}", p.file_name().unwrap().to_string_lossy()));
        }
    }
    let mut checked = 0;
    for rel in &docs {
        let text = std::fs::read_to_string(root().join(rel)).unwrap();
        let base = root().join(rel).parent().unwrap().to_path_buf();
        for (_, target) in text.match_indices("](").map(|(i, _)| {
            let rest = &text[i + 2..];
            (i, &rest[..rest.find(')').unwrap_or(rest.len())])
        }) {
            if target.starts_with("http") || target.is_empty() {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let path = if file.is_empty() {
                root().join(rel)
            } else {
                base.join(file)
            };
            assert!(path.exists(), "{rel}: link {target}: no {}", path.display());
            if !anchor.is_empty() {
                let there = std::fs::read_to_string(&path).unwrap();
                assert!(
                    anchors(&there).iter().any(|a| a == anchor),
                    "{rel}: link {target}: no heading with that anchor"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 10, "only {checked} links found");
}

#[test]
fn every_help_fits_a_terminal_and_shows_an_example() {
    let bin = env!("CARGO_BIN_EXE_accel-cal");
    let subcommands = [
        "demo",
        "static",
        "log",
        "live",
        "batch",
        "turntable",
        "thermal",
        "apply",
        "allan",
        "convert",
    ];
    for args in
        std::iter::once(vec!["--help"]).chain(subcommands.iter().map(|s| vec![*s, "--help"]))
    {
        let out = Command::new(bin)
            .args(&args)
            .env("COLUMNS", "100")
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}");
        let help = String::from_utf8(out.stdout).unwrap();
        let widest = help.lines().map(|l| l.chars().count()).max().unwrap_or(0);
        assert!(
            widest <= 100,
            "{args:?}: a line of {widest} columns\n{help}"
        );
        let lines = help.lines().count();
        assert!(lines <= 80, "{args:?}: {lines} lines\n{help}");
        assert!(help.contains("Example: "), "{args:?}: no example\n{help}");
    }
    // The top level lists every subcommand.
    let out = Command::new(bin).arg("--help").output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    for s in subcommands {
        assert!(help.contains(&format!("  {s} ")), "{s} not listed:\n{help}");
    }
}
