//! `telesync teleop …` and `telesync node ROLE …`: the on-line system (master, camera,
//! controller and robot as Zenoh nodes) lives in the separate `telesync-net` binary, so that
//! this one never builds Zenoh. As cargo does with its external subcommands, these run the
//! `telesync-net` found beside the current executable with the same arguments, in place of this
//! process (its exit status is theirs).

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{bail, Context, Result};

/// Name of the on-line binary.
pub const NET_BINARY: &str = "telesync-net";

/// The `telesync-net` beside the running executable.
pub fn net_binary() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find the telesync executable")?;
    let dir = exe
        .parent()
        .context("the telesync executable has no folder")?;
    let path = dir.join(format!("{NET_BINARY}{}", std::env::consts::EXE_SUFFIX));
    if !path.is_file() {
        bail!(
            "the on-line commands need the {NET_BINARY} binary, which is not in {} (it is \
             built apart because Zenoh is heavy): run `cargo build --release -p telesync-net`",
            dir.display()
        );
    }
    Ok(path)
}

/// Runs `telesync-net SUBCOMMAND ARGS…`; returns only if it could not be started.
pub fn exec(subcommand: &str, args: &[OsString]) -> Result<()> {
    let path = net_binary()?;
    let mut cmd = Command::new(&path);
    cmd.arg(subcommand).args(args);
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        Err(e).with_context(|| format!("cannot run {}", path.display()))
    }
    #[cfg(not(unix))]
    {
        let status = cmd
            .status()
            .with_context(|| format!("cannot run {}", path.display()))?;
        std::process::exit(status.code().unwrap_or(1));
    }
}
