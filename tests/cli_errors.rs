//! How the CLI fails: each cause of an error said once, one line; output cut short by a closed
//! pipe ends quietly.

mod common;
use common::*;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

#[test]
fn a_missing_file_says_its_os_error_once() {
    for args in [
        vec![
            "record",
            "--scenario",
            "/nonexistent/s.toml",
            "--policy",
            "P1",
            "--out",
            "/tmp/never.mcap",
        ],
        vec!["verify", "/nonexistent/x.mcap"],
        vec!["info", "/nonexistent/x.mcap"],
    ] {
        let (code, _, err) = graspcue(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert_eq!(
            err.matches("No such file or directory").count(),
            1,
            "{args:?}: {err}"
        );
        assert!(err.contains("/nonexistent/"), "{err}");
    }
}

#[test]
fn dump_into_a_closed_pipe_ends_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_graspcue"))
        .args(["dump", "datasets/golden/task1-p7-seed18.mcap"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("# graspcue-log dump"), "{first}");
    // The reader has gone (as `head -1` does); the dump must stop without a panic or an error.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.is_empty(), "stderr: {err}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{:?}", out.status);
    }
}
