//! `enclose router`: a Zenoh session in router mode, for runs across machines (every process
//! a client of it) and for the `router-restart` fault. Zenoh's own routing: no broker of ours.

use std::time::Duration;

use anyhow::{Context, Result};
use enclose_node::session::{DefaultRole, ZenohArgs};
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
    /// Zenoh's low-latency transport on every link (for a run whose config says
    /// `[transport] lowlatency = true`; every client must use it too).
    #[arg(long)]
    pub lowlatency: bool,
}

/// Run a router until Ctrl-C or SIGTERM.
pub fn run(args: &RouterArgs) -> Result<()> {
    let mut listen = args.listen.clone();
    if listen.is_empty() && args.zenoh_config.is_none() {
        listen.push(enclose_node::session::DEFAULT_ENDPOINT.to_string());
    }
    let zenoh = ZenohArgs {
        mode: Some("router".into()),
        listen,
        zenoh_config: args.zenoh_config.clone(),
        lowlatency: args.lowlatency,
        ..Default::default()
    };
    let config = zenoh.to_config(DefaultRole::Listener, Duration::from_secs(5))?;
    let endpoints = listen_endpoints(&config.get_json("listen/endpoints").unwrap_or_default());
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the router: {e}"))?;
    let (tx, rx) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = tx.send(());
    })
    .context("installing the Ctrl-C handler")?;
    // The line a launcher or a test waits for, and how to connect, in one write. Whoever
    // reads it may go away after the first line (a closed pipe): the router goes on.
    let mut said = format!(
        "enclose router: listening on {} (zid {})\n",
        if endpoints.is_empty() {
            "Zenoh's default endpoints (the config file names none)".to_string()
        } else {
            endpoints.join(", ")
        },
        session.zid()
    );
    if let Some(first) = endpoints.first() {
        said.push_str(&how_to_connect(first));
        said.push('\n');
    }
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = out.write_all(said.as_bytes());
        let _ = out.flush();
    }
    let _ = rx.recv();
    tracing::info!("router stopping");
    session.close().wait().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

/// The endpoints of a Zenoh config's `listen/endpoints` (JSON): a list, or a list per
/// mode, of which the router's.
fn listen_endpoints(json: &str) -> Vec<String> {
    if let Ok(list) = serde_json::from_str::<Vec<String>>(json) {
        return list;
    }
    serde_json::from_str::<std::collections::BTreeMap<String, Vec<String>>>(json)
        .ok()
        .and_then(|mut per_mode| per_mode.remove("router"))
        .unwrap_or_default()
}

/// How the processes of a run reach a router listening on `endpoint`; a wildcard address
/// is one of this machine's, which the router cannot name.
fn how_to_connect(endpoint: &str) -> String {
    let reach = ["0.0.0.0", "[::]"]
        .iter()
        .find_map(|any| {
            endpoint
                .split_once(any)
                .map(|(proto, port)| format!("{proto}<this machine's address>{port}"))
        })
        .unwrap_or_else(|| endpoint.to_string());
    let local = endpoint.contains("127.0.0.1") || endpoint.contains("localhost");
    format!(
        "  connect to it with `enclose run CONFIG --router {reach}`, or start each process with `--mode client --connect {reach}` (or ENCLOSE_CONNECT={reach}){}",
        if local {
            "; it listens on loopback: from this machine only"
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_router_says_where_it_listens_and_how_to_connect() {
        assert_eq!(
            listen_endpoints(r#"["tcp/0.0.0.0:7447","tls/0.0.0.0:7448"]"#),
            ["tcp/0.0.0.0:7447", "tls/0.0.0.0:7448"]
        );
        assert_eq!(
            listen_endpoints(r#"{"router":["tls/10.0.0.1:7447"],"peer":["tcp/x:1"]}"#),
            ["tls/10.0.0.1:7447"]
        );
        assert!(listen_endpoints("null").is_empty());
        let any = how_to_connect("tcp/0.0.0.0:7447");
        assert!(
            any.contains("--router tcp/<this machine's address>:7447"),
            "{any}"
        );
        assert!(!any.contains("loopback"), "{any}");
        let local = how_to_connect("tcp/127.0.0.1:7447");
        assert!(local.contains("--connect tcp/127.0.0.1:7447"), "{local}");
        assert!(local.contains("from this machine only"), "{local}");
    }
}
