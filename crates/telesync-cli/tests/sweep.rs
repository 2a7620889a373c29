//! `telesync sweep`: bounded arguments, and shards merged on the command line into the files of
//! the unsharded sweep.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn telesync() -> Command {
    Command::new(env!("CARGO_BIN_EXE_telesync"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("telesync-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn out_of_range_arguments_name_their_bound() {
    let cases: [(&[&str], &str); 7] = [
        (&["--count", "0"], "expected 1 to 100000"),
        (&["--duration", "5"], "expected 10 to 600 s"),
        (&["--jobs", "1000"], "expected 1 to 256"),
        (&["--shard", "3/2"], "expected 1 ≤ K ≤ N ≤ 10000"),
        (
            &["--methods", "paper,teleport"],
            "unknown method \"teleport\"",
        ),
        (
            &["--count", "10", "--scenarios", "3,10"],
            "scenario 10 is not in a sweep of --count 10 (0 to 9)",
        ),
        (&["--scenarios", "3,x"], "\"x\" is not an index"),
    ];
    for (args, message) in cases {
        let output = telesync().arg("sweep").args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}

fn sweep_json(dir: &Path) -> Value {
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    // Step times are measured, not computed: they differ from run to run.
    for run in v["runs"].as_array_mut().unwrap() {
        run["step_p50_ns"] = Value::Null;
        run["step_p99_ns"] = Value::Null;
        run["wall_s"] = Value::Null;
    }
    for m in v["methods"].as_array_mut().unwrap() {
        m["step_p50_ns"] = Value::Null;
        m["step_p99_ns"] = Value::Null;
        m["real_time_factor_p50"] = Value::Null;
    }
    v
}

#[test]
fn merged_shards_equal_the_whole_sweep() {
    let base = temp_dir("merge");
    let common = [
        "sweep",
        "--count",
        "3",
        "--duration",
        "10",
        "--methods",
        "pid_only,potential_field",
        "--quiet",
        "--no-figures",
    ];
    let run = |extra: &[&str], out: &Path| {
        let status = telesync()
            .args(common)
            .args(extra)
            .arg("--out")
            .arg(out)
            .status()
            .unwrap();
        assert!(status.success());
    };
    run(&["--jobs", "1"], &base.join("whole"));
    run(&["--shard", "1/2", "--jobs", "2"], &base.join("a"));
    run(&["--shard", "2/2", "--jobs", "2"], &base.join("b"));
    let status = telesync()
        .args(["sweep", "merge", "--no-figures"])
        .arg(base.join("a"))
        .arg(base.join("b"))
        .arg("--out")
        .arg(base.join("merged"))
        .status()
        .unwrap();
    assert!(status.success());
    let whole = sweep_json(&base.join("whole"));
    assert_eq!(whole["scenarios"].as_array().unwrap().len(), 3);
    assert_eq!(whole, sweep_json(&base.join("merged")));
    assert_ne!(whole, sweep_json(&base.join("a")));
    std::fs::remove_dir_all(&base).ok();
}
