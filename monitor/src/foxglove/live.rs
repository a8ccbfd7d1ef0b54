//! The run served live to Foxglove: the same messages as `recording.mcap`'s Foxglove
//! channels ([`super::Views`]), over the Foxglove WebSocket protocol, by the `foxglove` SDK's
//! server (`enclose-monitor --foxglove [ADDR]`, `enclose run --foxglove [ADDR]`).
//!
//! A message is serialised only while some client is subscribed to its topic: with no
//! Foxglove connected, serving costs the monitor nothing per tick but building the views.

use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::{Context, FoxgloveError, RawChannel, Schema, WebSocketServerHandle};
use serde::Serialize;

use super::{scene, InvariantsFrame, TickViews, INVARIANTS_TOPIC, PATHS_TOPIC, SCENE_TOPIC};
use crate::recording::json_schema;

/// Where `--foxglove` serves when given no address: Foxglove's own default connection.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The server could not listen.
    #[error("serving Foxglove on {addr} (is something else on that port? choose another with `--foxglove HOST:PORT`, or port 0 for a free one)")]
    Serve {
        /// The address asked for.
        addr: SocketAddr,
        /// What the SDK said.
        #[source]
        source: FoxgloveError,
    },
    /// A channel could not be declared.
    #[error("declaring the Foxglove channel {topic}")]
    Channel {
        /// Its topic.
        topic: &'static str,
        /// What the SDK said.
        #[source]
        source: FoxgloveError,
    },
}

/// Serialise `msg` into `buf` and send it on `channel`, if anyone listens.
fn send<T: Serialize>(buf: &mut Vec<u8>, channel: &RawChannel, msg: &T) {
    if !channel.has_sinks() {
        return;
    }
    buf.clear();
    match serde_json::to_writer(&mut *buf, msg) {
        Ok(()) => channel.log(buf),
        Err(e) => tracing::warn!(topic = channel.topic(), "not sent to Foxglove: {e}"),
    }
}

/// The live server and its three channels.
pub struct Live {
    /// Held for as long as we serve: the channels close when their context is dropped.
    _context: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    addr: SocketAddr,
    scene: Arc<RawChannel>,
    paths: Arc<RawChannel>,
    invariants: Arc<RawChannel>,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live").field("addr", &self.addr).finish()
    }
}

impl Live {
    /// Serve on `addr` (port 0: a free one; [`Live::addr`] says which). Blocking: call it
    /// outside any async runtime (the SDK starts its own).
    pub fn serve(addr: SocketAddr) -> Result<Self, LiveError> {
        let ctx = Context::new();
        let channel = |topic: &'static str, schema: Schema| {
            ctx.channel_builder(topic)
                .message_encoding("json")
                .schema(schema)
                .build_raw()
                .map_err(|source| LiveError::Channel { topic, source })
        };
        let scene_schema = || {
            Schema::new(
                scene::SCENE_UPDATE_NAME,
                "jsonschema",
                scene::SCENE_UPDATE_SCHEMA.as_bytes(),
            )
        };
        let (name, data) = json_schema::<InvariantsFrame>();
        let scene = channel(SCENE_TOPIC, scene_schema())?;
        let paths = channel(PATHS_TOPIC, scene_schema())?;
        let invariants = channel(INVARIANTS_TOPIC, Schema::new(name, "jsonschema", data))?;
        let server = ctx
            .websocket_server()
            .name("enclose-monitor")
            .bind(addr.ip().to_string(), addr.port())
            .start_blocking()
            .map_err(|source| LiveError::Serve { addr, source })?;
        Ok(Self {
            _context: ctx,
            addr: SocketAddr::new(addr.ip(), server.port()),
            server: Some(server),
            scene,
            paths,
            invariants,
            buf: Vec::new(),
        })
    }

    /// Where it listens (the real port when asked for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Send one tick's views to whoever is subscribed.
    pub fn publish(&mut self, views: &TickViews) {
        send(&mut self.buf, &self.scene, &views.scene);
        if let Some(paths) = &views.paths {
            send(&mut self.buf, &self.paths, paths);
        }
        send(&mut self.buf, &self.invariants, &views.invariants);
    }

    /// Stop serving: clients are told the server is gone.
    pub fn stop(mut self) {
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
    }
}
