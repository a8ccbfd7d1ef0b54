//! `enclose router`: a Zenoh session in router mode, for runs across machines (every process
//! a client of it) and for the `router-restart` fault. Zenoh's own routing: no broker of ours.

use std::time::Duration;

use anyhow::{Context, Result};
use enclose_core::session::{DefaultRole, ZenohArgs};
use zenoh::Wait;

/// Arguments of `enclose router`.
#[derive(Debug, clap::Args)]
pub struct RouterArgs {
    /// Endpoint to listen on (repeatable), e.g. `tcp/0.0.0.0:7447` [default: the config
    /// file's, else tcp/127.0.0.1:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A stock Zenoh JSON5 configuration file (ACLs, TLS...); `--listen` applies on top.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<std::path::PathBuf>,
}

/// Run a router until Ctrl-C or SIGTERM.
#[allow(clippy::print_stdout)]
pub fn run(args: &RouterArgs) -> Result<()> {
    let mut listen = args.listen.clone();
    if listen.is_empty() && args.zenoh_config.is_none() {
        listen.push(enclose_core::session::DEFAULT_ENDPOINT.to_string());
    }
    let zenoh = ZenohArgs {
        mode: Some("router".into()),
        listen: listen.clone(),
        zenoh_config: args.zenoh_config.clone(),
        ..Default::default()
    };
    let session = zenoh
        .open(DefaultRole::Listener, Duration::from_secs(5))
        .context("opening the router")?;
    let (tx, rx) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = tx.send(());
    })
    .context("installing the Ctrl-C handler")?;
    // The line a launcher or a test waits for.
    println!(
        "enclose router: listening on {} (zid {})",
        if listen.is_empty() {
            "the config file's endpoints".to_string()
        } else {
            listen.join(", ")
        },
        session.zid()
    );
    let _ = rx.recv();
    tracing::info!("router stopping");
    session.close().wait().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}
