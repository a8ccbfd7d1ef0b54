//! Logging for every binary: `tracing` to stderr, filtered by
//! `RUST_LOG`, with Zenoh's own chatter kept at `warn` unless asked for.

/// Install the subscriber. `default` is the filter used when `RUST_LOG` is unset, e.g.
/// `"info"`. Safe to call once per process; a second call is ignored.
pub fn init(default: &str) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env()
        // Zenoh warns once per peer session that gossip is off; with scouting off on
        // purpose and no region gateways, that warning says nothing about our setup. A
        // refused session (a secure router that does not accept our credentials) logs an
        // error per attempt, several a second, that never says why: the session's own error
        // says what to check (`session::ZenohArgs::open`). A client of a Unix socket (the
        // launcher's, on network-namespace hosts) warns on each reconnection attempt once the
        // run is over and the socket gone; a listener that cannot bind fails its open anyway.
        .unwrap_or_else(|_| {
            EnvFilter::new(format!(
                "{default},zenoh=warn,zenoh::net::routing::hat::peer=error,zenoh_transport::unicast::establishment=off,zenoh_link_unixsock_stream=error"
            ))
        });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}
