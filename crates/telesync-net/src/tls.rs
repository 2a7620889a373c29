//! Zenoh's TLS transport with mutual authentication: who may talk to the nodes.
//!
//! With `--tls-cert FILE --tls-key FILE --tls-ca FILE` a node speaks only TLS (`tls/HOST:PORT`
//! endpoints; Zenoh's link whitelist is set to `tls`, so a plain `tcp/` peer is refused at the
//! first byte). On every link both ends present their certificate and check the other's against
//! the CA (`enable_mtls`): a peer without a certificate that the CA signed cannot finish the
//! handshake, so it cannot publish, subscribe or even appear as a peer. The connecting end also
//! checks that the listener's certificate names the host it dialled (`verify_name_on_connect`):
//! a certificate for `tls/127.0.0.1:7447` must carry `IP:127.0.0.1` in its subjectAltName.
//! How to make the certificates: docs/tls.md.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use zenoh::Config;

/// This node's TLS identity and the CA it trusts; all three or none.
#[derive(Debug, Clone, Default, Args)]
pub struct TlsArgs {
    /// This node's certificate (PEM), signed by --tls-ca. Turns on TLS with mutual
    /// authentication: every endpoint must then be tls/HOST:PORT.
    #[arg(long, value_name = "FILE", requires_all = ["tls_key", "tls_ca"])]
    pub tls_cert: Option<PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, value_name = "FILE", requires_all = ["tls_cert", "tls_ca"])]
    pub tls_key: Option<PathBuf>,
    /// The certificate authority (PEM) a peer's certificate must be signed by.
    #[arg(long, value_name = "FILE", requires_all = ["tls_cert", "tls_key"])]
    pub tls_ca: Option<PathBuf>,
}

/// The scheme of the endpoints a node uses: `tls` with TLS on, else `tcp`.
pub fn scheme(tls: bool) -> &'static str {
    if tls {
        "tls"
    } else {
        "tcp"
    }
}

/// A readable file's path as a JSON5 string, or an error naming what it was for.
fn file_value(path: &Path, what: &str) -> Result<String> {
    std::fs::File::open(path)
        .with_context(|| format!("cannot read the TLS {what} {}", path.display()))?;
    let s = path
        .to_str()
        .ok_or_else(|| anyhow!("the TLS {what} path {} is not UTF-8", path.display()))?;
    Ok(serde_json::to_string(s)?)
}

impl TlsArgs {
    /// Whether TLS is on (the three files were given; clap requires all or none).
    pub fn enabled(&self) -> bool {
        self.tls_cert.is_some()
    }

    /// The flags again, for a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut a = Vec::new();
        for (flag, path) in [
            ("--tls-cert", &self.tls_cert),
            ("--tls-key", &self.tls_key),
            ("--tls-ca", &self.tls_ca),
        ] {
            if let Some(p) = path {
                a.push(flag.to_string());
                a.push(p.display().to_string());
            }
        }
        a
    }

    /// Sets Zenoh's TLS keys in `c` for these files, with mutual authentication, and refuses
    /// an endpoint of any other scheme (it would let an unauthenticated peer in).
    pub fn apply(&self, c: &mut Config, endpoints: &[String]) -> Result<()> {
        let (Some(cert), Some(key), Some(ca)) = (&self.tls_cert, &self.tls_key, &self.tls_ca)
        else {
            return Ok(());
        };
        if let Some(e) = endpoints.iter().find(|e| !e.starts_with("tls/")) {
            bail!("{e}: with --tls-cert every endpoint must be tls/HOST:PORT");
        }
        let cert = file_value(cert, "certificate")?;
        let key = file_value(key, "private key")?;
        let ca = file_value(ca, "CA certificate")?;
        let settings = [
            ("transport/link/protocols", "[\"tls\"]".to_string()),
            ("transport/link/tls/root_ca_certificate", ca),
            ("transport/link/tls/listen_certificate", cert.clone()),
            ("transport/link/tls/listen_private_key", key.clone()),
            ("transport/link/tls/connect_certificate", cert),
            ("transport/link/tls/connect_private_key", key),
            ("transport/link/tls/enable_mtls", "true".to_string()),
            (
                "transport/link/tls/verify_name_on_connect",
                "true".to_string(),
            ),
        ];
        for (k, v) in settings {
            c.insert_json5(k, &v)
                .map_err(|e| anyhow!("Zenoh config {k} = {v}: {e}"))?;
        }
        Ok(())
    }
}
