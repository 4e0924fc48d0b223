//! The live view: a running study's or crowd's channels served over the
//! Foxglove WebSocket protocol (Foxglove's SDK), so that Foxglove, or any
//! client of the protocol, connects while the run goes on.
//!
//! A study's view carries the same channels, types and messages as its
//! recording (`--record`; it needs none); a crowd's, its progress after
//! every chunk (`/crowd/progress`, `affcore_msgs/CrowdProgress`). Messages
//! are stamped with the simulated clock, which the server also broadcasts
//! as its time. The server starts with the run and stops at its end; it
//! never opens a port
//! unless asked (`--live ADDR`, loopback unless the address names another
//! interface); a client that connects late sees the messages from then on,
//! and one that disconnects does not disturb the run, whose outputs are the
//! same with or without the view. The run is paced to the simulated clock
//! (`--live-pace`, simulated seconds a wall second; 1 by default, so a
//! session plays in real time; 0 for as fast as it runs).
//!
//! Clients reach the view through a gate ([`crate::io::gate`]) on the
//! address asked for; Foxglove's server listens on a loopback port behind
//! it. The gate refuses a browser page of another origin than Foxglove's
//! web app, more than 64 connections at once and a handshake slower than
//! 10 s; on an address that is not loopback it also asks for the access
//! token (`--live-token`, or a fresh one printed once) and the run warns
//! that the view is reachable from other machines.

use crate::error::{SettingError, refuse};
use std::str::FromStr;

use anyhow::Result;

pub use server::Live;

/// Where the live view listens.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveAddr {
    /// The interface (127.0.0.1 unless named).
    pub host: String,
    /// The port (0 for any free one).
    pub port: u16,
}

impl FromStr for LiveAddr {
    type Err = String;

    /// `PORT`, `HOST:PORT` or `[IPv6]:PORT`.
    fn from_str(text: &str) -> Result<LiveAddr, String> {
        let bad = |why: &str| format!("`{text}`: {why} (PORT, HOST:PORT or [IPv6]:PORT)");
        let (host, port) = match text.rsplit_once(':') {
            Some((host, port)) => {
                let host = host
                    .strip_prefix('[')
                    .and_then(|h| h.strip_suffix(']'))
                    .unwrap_or(host);
                if host.is_empty() || host.contains(':') && !text.starts_with('[') {
                    return Err(bad("not an address"));
                }
                (host.to_owned(), port)
            }
            None => ("127.0.0.1".to_owned(), text),
        };
        let port = port
            .parse::<u16>()
            .map_err(|_| bad("the port is not a number in 0..=65535"))?;
        Ok(LiveAddr { host, port })
    }
}

/// The live view's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveSpec {
    /// Where it listens.
    pub addr: LiveAddr,
    /// Simulated seconds a wall second (0: no pacing).
    pub pace: f64,
    /// The access token clients must give (none: a fresh one where the
    /// address is not loopback, none on loopback).
    pub token: Option<String>,
}

/// The origins whose pages may open the live view in a browser: Foxglove's
/// web app.
pub const FOXGLOVE_ORIGINS: [&str; 2] = ["https://app.foxglove.dev", "https://studio.foxglove.dev"];

/// The most clients connected at once.
pub const MAX_CLIENTS: usize = 64;

/// The time a client has for its opening handshake.
pub const HANDSHAKE_SECONDS: u64 = 10;

impl LiveSpec {
    /// Checks the pace; the error names the option and the value.
    pub fn validate(&self) -> Result<(), SettingError> {
        if !(self.pace.is_finite() && self.pace >= 0.0) {
            refuse!(
                "--live-pace",
                "--live-pace {}: must be a finite number of simulated seconds a second, at least 0",
                self.pace
            );
        }
        Ok(())
    }
}

#[cfg(feature = "live")]
mod server {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};

    use anyhow::{Context as _, Result};
    use foxglove::websocket::Capability;
    use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

    use super::LiveSpec;

    /// A running live view, shared by the experiments of a run.
    pub struct Live {
        context: Arc<Context>,
        server: Mutex<Option<foxglove::WebSocketServerHandle>>,
        /// The access token the view made (the user gave none).
        fresh: Option<String>,
        /// The gate's runtime (dropped at the stop: it stops accepting).
        gate: Mutex<Option<tokio::runtime::Runtime>>,
        port: u16,
        channels: Mutex<HashMap<String, Arc<RawChannel>>>,
        pace: f64,
        /// The wall time and simulated time the pace counts from (set at the
        /// first tick, and again when the clock starts over in the next
        /// experiment).
        origin: Mutex<Option<(Instant, u64)>>,
    }

    impl Live {
        /// Starts the server behind its gate; an address that cannot be
        /// listened on is an error naming it.
        pub(crate) fn start(spec: &LiveSpec) -> Result<Live> {
            spec.validate()?;
            let shown = format!("{}:{}", spec.addr.host, spec.addr.port);
            let listener = std::net::TcpListener::bind((spec.addr.host.as_str(), spec.addr.port))
                .with_context(|| format!("live view: cannot listen on {shown}"))?;
            let local = listener
                .local_addr()
                .with_context(|| format!("live view: {shown}"))?;
            let context = Context::new();
            let server = WebSocketServer::new()
                .name(format!("affcore {}", env!("CARGO_PKG_VERSION")))
                .bind("127.0.0.1", 0)
                .capabilities([Capability::Time])
                .context(&context)
                .start_blocking()
                .context("live view: cannot start Foxglove's server on a loopback port")?;
            let token = match &spec.token {
                Some(token) => Some(token.clone()),
                None if local.ip().is_loopback() => None,
                None => Some(
                    crate::io::token::random_token()
                        .context("live view: cannot make an access token")?,
                ),
            };
            if !local.ip().is_loopback() {
                eprintln!(
                    "warning: the live view listens on {local}, which other machines can reach; \
                     clients need its access token"
                );
            }
            // A fresh token is shown once, in the view's address.
            let fresh = token.clone().filter(|_| spec.token.is_none());
            let rules = Arc::new(crate::io::gate::GateRules {
                token,
                origins: super::FOXGLOVE_ORIGINS.map(str::to_owned).to_vec(),
                max_connections: super::MAX_CLIENTS,
                head_timeout: Duration::from_secs(super::HANDSHAKE_SECONDS),
            });
            listener
                .set_nonblocking(true)
                .with_context(|| format!("live view: {shown}"))?;
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(1)
                .enable_io()
                .enable_time()
                .thread_name("affcore-live-gate")
                .build()
                .context("live view: cannot start the gate's runtime")?;
            let upstream = std::net::SocketAddr::from(([127, 0, 0, 1], server.port()));
            let listener = {
                let _entered = runtime.enter();
                tokio::net::TcpListener::from_std(listener)
                    .with_context(|| format!("live view: {shown}"))?
            };
            runtime.spawn(crate::io::gate::serve(listener, upstream, rules));
            Ok(Live {
                context,
                fresh,
                port: local.port(),
                gate: Mutex::new(Some(runtime)),
                server: Mutex::new(Some(server)),
                channels: Mutex::new(HashMap::new()),
                pace: spec.pace,
                origin: Mutex::new(None),
            })
        }

        /// The port it listens on (the gate's).
        pub fn port(&self) -> u16 {
            self.port
        }

        /// The address a client opens on `host`, with the token the view
        /// made if it made one (a token the user gave is not repeated).
        pub fn url(&self, host: &str) -> String {
            match &self.fresh {
                Some(token) => format!("ws://{host}:{}/?token={token}", self.port),
                None => format!("ws://{host}:{}", self.port),
            }
        }

        /// Publishes one encoded message on `topic`; its first message
        /// brings the schema (name, encoding, text) the channel is
        /// advertised with.
        pub(crate) fn publish(
            &self,
            topic: &str,
            schema: Option<(&str, &str, &[u8])>,
            message_encoding: &str,
            t_ns: u64,
            data: &[u8],
        ) -> Result<()> {
            let mut channels = self.channels.lock().unwrap_or_else(|e| e.into_inner());
            let channel = match channels.get(topic) {
                Some(c) => c,
                None => {
                    let Some((name, encoding, text)) = schema else {
                        anyhow::bail!("live view: {topic}: a first message without its schema");
                    };
                    let channel = ChannelBuilder::new(topic)
                        .context(&self.context)
                        .message_encoding(message_encoding)
                        .schema(Schema::new(name, encoding, text.to_vec()))
                        .build_raw()
                        .with_context(|| format!("live view: channel {topic}"))?;
                    channels.entry(topic.to_owned()).or_insert(channel)
                }
            };
            channel.log_with_meta(
                data,
                PartialMetadata {
                    log_time: Some(t_ns),
                },
            );
            Ok(())
        }

        /// An experiment begins: the pace counts from its first tick.
        pub fn begin(&self) {
            *self.origin.lock().unwrap_or_else(|e| e.into_inner()) = None;
        }

        /// The simulated clock reached `t_ns`: broadcast it, and wait until
        /// the wall clock has caught up with the pace.
        pub fn tick(&self, t_ns: u64) {
            if let Some(server) = &*self.server.lock().unwrap_or_else(|e| e.into_inner()) {
                server.broadcast_time(t_ns);
            }
            if self.pace > 0.0 {
                let (wall, t0) = {
                    let mut origin = self.origin.lock().unwrap_or_else(|e| e.into_inner());
                    match *origin {
                        Some((wall, t0)) if t_ns >= t0 => (wall, t0),
                        _ => *origin.insert((Instant::now(), t_ns)),
                    }
                };
                let due = Duration::from_secs_f64((t_ns - t0) as f64 / 1e9 / self.pace);
                if let Some(wait) = due.checked_sub(wall.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
        }

        /// Stops the server: clients are told and disconnected.
        pub fn stop(&self) {
            let server = self.server.lock().unwrap_or_else(|e| e.into_inner()).take();
            if let Some(server) = server {
                server.stop().wait_blocking();
            }
            let gate = self.gate.lock().unwrap_or_else(|e| e.into_inner()).take();
            if let Some(gate) = gate {
                gate.shutdown_background();
            }
        }
    }
}

/// A build without the `live` feature: `--live` is refused.
#[cfg(not(feature = "live"))]
mod server {
    use anyhow::{Result, bail};

    use super::LiveSpec;

    /// No live view in this build (it cannot be made).
    pub struct Live(std::convert::Infallible);

    impl Live {
        /// Refuses: this build has no live view.
        pub(crate) fn start(spec: &LiveSpec) -> Result<Live> {
            spec.validate()?;
            bail!(
                "--live: this build of affcore has no live view (built without the `live` feature)"
            )
        }

        /// The port.
        pub fn port(&self) -> u16 {
            match self.0 {}
        }

        /// The address.
        pub fn url(&self, _: &str) -> String {
            match self.0 {}
        }

        /// Publishes a message.
        pub(crate) fn publish(
            &self,
            _: &str,
            _: Option<(&str, &str, &[u8])>,
            _: &str,
            _: u64,
            _: &[u8],
        ) -> Result<()> {
            match self.0 {}
        }

        /// An experiment begins.
        pub fn begin(&self) {
            match self.0 {}
        }

        /// The clock reached a time.
        pub fn tick(&self, _: u64) {
            match self.0 {}
        }

        /// Stops.
        pub fn stop(&self) {
            match self.0 {}
        }
    }
}
