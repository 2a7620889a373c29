//! `telesync teleop` and `telesync node` run the `telesync-net` beside the executable with the
//! same arguments, and say how to build it when it is absent. The executable is copied into a
//! fresh folder so that what lies beside it is what the test puts there.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, MutexGuard};

/// The tests take turns: an executable one test writes can be held open for writing by a child
/// the other test forks at that moment, and executing it then fails with "Text file busy".
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn turn() -> MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn lone_telesync(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("telesync");
    std::fs::copy(env!("CARGO_BIN_EXE_telesync"), &exe).unwrap();
    exe
}

#[test]
fn without_telesync_net_beside_it_the_error_names_the_build_command() {
    let _turn = turn();
    let exe = lone_telesync("online-absent");
    for sub in [&["teleop"][..], &["node", "robot", "--help"][..]] {
        let out = Command::new(&exe).args(sub).output().unwrap();
        assert!(!out.status.success(), "{sub:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("cargo build --release -p telesync-net"),
            "{sub:?}: {err}"
        );
        assert!(err.contains("telesync-net"), "{err}");
    }
}

#[cfg(unix)]
#[test]
fn the_arguments_and_the_exit_status_pass_through() {
    use std::os::unix::fs::PermissionsExt;
    let _turn = turn();
    let exe = lone_telesync("online-present");
    // A stand-in for telesync-net: prints its arguments, exits with 3.
    let net = exe.with_file_name("telesync-net");
    std::fs::write(&net, "#!/bin/sh\necho \"$@\"\nexit 3\n").unwrap();
    std::fs::set_permissions(&net, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = Command::new(&exe)
        .args(["teleop", "s.toml", "--fault", "kill:camera@10", "--help"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "teleop s.toml --fault kill:camera@10 --help"
    );
    let out = Command::new(&exe)
        .args(["node", "controller", "--connect", "tcp/127.0.0.1:7447"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "node controller --connect tcp/127.0.0.1:7447"
    );
}
