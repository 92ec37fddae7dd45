//! The help text of every command is a committed golden file, `docs/cli-help.txt`.
//!
//! The test walks the command tree from `frostbed --help` (each "Commands:" section
//! names the subcommands to visit), so a new subcommand is covered without editing
//! this file. A change to any flag, default or description shows up as a diff of the
//! golden file in review. After an intended change, regenerate it with
//! `FROSTBED_BLESS=1 cargo test --release --test frostbed cli_help`.

use super::common::frostbed;

/// `frostbed <path> --help`, and the same for each of its subcommands, depth first.
fn walk(path: &mut Vec<String>, out: &mut String) {
    let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
    args.push("--help");
    let o = frostbed(&args);
    assert!(o.status.success(), "frostbed {args:?} failed");
    let text = String::from_utf8(o.stdout).expect("help is UTF-8");
    out.push_str(&format!("$ frostbed {}\n{text}\n", args.join(" ")));
    let subs: Vec<String> = text
        .lines()
        .skip_while(|l| l.trim_end() != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    for s in subs {
        path.push(s);
        walk(path, out);
        path.pop();
    }
}

#[test]
fn cli_help_matches_the_golden_file() {
    let mut now = String::new();
    walk(&mut Vec::new(), &mut now);
    // Every subcommand of the top level is in it, nested ones too.
    for c in [
        "simulate",
        "run",
        "study convergence",
        "bench stages",
        "regress",
    ] {
        assert!(now.contains(&format!("$ frostbed {c} --help\n")), "{c}");
    }
    let path = crate::common::repo().join("docs/cli-help.txt");
    if std::env::var_os("FROSTBED_BLESS").is_some() {
        std::fs::write(&path, &now).expect("write docs/cli-help.txt");
        return;
    }
    let golden = std::fs::read_to_string(&path).unwrap_or_default();
    if golden != now {
        let line = golden
            .lines()
            .zip(now.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| golden.lines().count().min(now.lines().count()));
        panic!(
            "the help text differs from docs/cli-help.txt from line {}:\n  golden: {:?}\n  now:    {:?}\n\
             If the change is intended: FROSTBED_BLESS=1 cargo test --release --test frostbed cli_help",
            line + 1,
            golden.lines().nth(line).unwrap_or("<end>"),
            now.lines().nth(line).unwrap_or("<end>"),
        );
    }
}
