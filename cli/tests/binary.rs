//! The real `bladec` binary as a user starts it: from any working
//! directory, with the environment's `NO_COLOR`, and the exit-code table
//! that `--help` prints matching `docs/cli.md`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bladec() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bladec"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A fresh empty folder for one test.
fn empty_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("binary-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the target tmp dir is writable");
    dir
}

fn text(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn shipped_scenes_work_from_any_folder_and_nothing_is_written_unasked() {
    let dir = empty_dir("cwd");
    let out = bladec().args(["run", "--scene", "calvin", "--task", "1", "--seed", "3"]).current_dir(&dir).output().expect("bladec runs");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("success;"), "{}", text(&out));
    let left: Vec<_> = std::fs::read_dir(&dir).expect("dir").filter_map(|e| e.ok()).map(|e| e.file_name()).collect();
    assert!(left.is_empty(), "nothing is written into the working directory: {left:?}");
}

#[test]
fn no_color_and_color_flags_hold_for_every_command() {
    let bad = empty_dir("color").join("bad.pddl");
    std::fs::write(&bad, "(define (domain d) (:predicates (p)) (:action a :effect (q)))").expect("writable");
    let bad = bad.display().to_string();
    let esc = |o: &Output| o.stderr.contains(&0x1b);
    // `--color always` colours whatever standard error is, before or after the subcommand.
    let always = bladec().args(["--color", "always", "check", &bad]).output().expect("runs");
    assert!(esc(&always), "{}", text(&always));
    let always = bladec().args(["plan", &bad, &bad, "--color=always"]).output().expect("runs");
    assert!(esc(&always), "{}", text(&always));
    // A usage error is coloured as asked too.
    let usage = bladec().args(["--color", "always", "plan", "--time-limit", "nan", "a", "b"]).output().expect("runs");
    assert_eq!(usage.status.code(), Some(2));
    assert!(esc(&usage), "{}", text(&usage));
    // Not a terminal, or `never`: plain text, whatever NO_COLOR says.
    for args in [vec!["check", bad.as_str()], vec!["--color", "never", "check", bad.as_str()]] {
        let o = bladec().args(&args).env_remove("NO_COLOR").output().expect("runs");
        assert!(!esc(&o), "{args:?}: {}", text(&o));
    }
}

/// The rows of the exit-code table in `docs/cli.md`: (code, meaning).
fn documented_exit_codes() -> Vec<(u8, String)> {
    let doc = std::fs::read_to_string(repo().join("docs/cli.md")).expect("docs/cli.md exists");
    let section = doc.split("## Exit codes").nth(1).expect("docs/cli.md has an `## Exit codes` section");
    section
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.trim().trim_matches('|').split('|').map(str::trim).collect();
            Some((cells.first()?.parse::<u8>().ok()?, cells.get(1)?.to_string()))
        })
        .collect()
}

#[test]
fn the_exit_code_table_is_the_same_in_help_and_docs() {
    let help = bladec().arg("--help").output().expect("runs");
    assert_eq!(help.status.code(), Some(0));
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    let table: Vec<(u8, String)> = bladec::exit::TABLE.iter().map(|(c, m)| (*c, m.to_string())).collect();
    assert_eq!(documented_exit_codes(), table, "docs/cli.md's exit-code table differs from bladec::exit::TABLE");
    for (code, meaning) in &table {
        assert!(help.contains(&format!("{code:>3}  {meaning}")), "`bladec --help` lacks exit code {code}:\n{help}");
    }
}

/// A task blind A* needs minutes for: 24 independent switches to turn on.
fn slow_task(dir: &Path) -> (String, String) {
    let n = 24;
    let preds: String = (0..n).map(|i| format!("(on{i}) ")).collect();
    let actions: String =
        (0..n).map(|i| format!("(:action set{i} :effect (on{i}))\n(:action clear{i} :precondition (on{i}) :effect (not (on{i})))\n")).collect();
    let goal: String = (0..n).map(|i| format!("(on{i}) ")).collect();
    let d = dir.join("switches.pddl");
    let p = dir.join("all-on.pddl");
    std::fs::write(&d, format!("(define (domain switches) (:predicates {preds})\n{actions})")).expect("writable");
    std::fs::write(&p, format!("(define (problem all-on) (:domain switches) (:goal (and {goal})))")).expect("writable");
    (d.display().to_string(), p.display().to_string())
}

#[test]
fn a_signal_stops_the_run_and_leaves_no_temporary_behind() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = empty_dir(&format!("signal-{signal}"));
        let (d, p) = slow_task(&dir);
        let out = dir.join("plan.txt");
        std::fs::write(&out, "an earlier plan\n").expect("writable");
        let mut child = bladec()
            .args(["plan", &d, &p, "--search", "astar", "--heuristic", "blind", "-o", &out.display().to_string()])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("bladec starts");
        // The output's temporary exists while the search runs.
        let temporaries = || -> Vec<String> {
            std::fs::read_dir(&dir)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".tmp"))
                .collect()
        };
        let mut waited = 0;
        while temporaries().is_empty() && child.try_wait().ok().flatten().is_none() && waited < 6000 {
            std::thread::sleep(std::time::Duration::from_millis(10));
            waited += 1;
        }
        assert_eq!(temporaries().len(), 1, "the search is running with its output open");
        let killed = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().expect("kill runs");
        assert!(killed.success());
        let status = child.wait().expect("bladec exits");
        assert_eq!(status.code(), Some(code), "SIG{signal}");
        assert!(temporaries().is_empty(), "SIG{signal} left {:?}", temporaries());
        assert_eq!(std::fs::read_to_string(&out).expect("still there"), "an earlier plan\n", "the earlier output is untouched");
    }
}

#[test]
fn an_output_that_is_an_input_is_refused_before_anything_is_written() {
    let dir = empty_dir("out-is-input");
    let (d, p) = slow_task(&dir);
    let before = std::fs::read_to_string(&p).expect("readable");
    let o = bladec().args(["plan", "-o", &p, &d, &p]).output().expect("runs");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is also an input"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&p).expect("readable"), before);
}
