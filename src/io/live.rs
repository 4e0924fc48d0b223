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
}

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
        port: u16,
        channels: Mutex<HashMap<String, Arc<RawChannel>>>,
        pace: f64,
        /// The wall time and simulated time the pace counts from (set at the
        /// first tick, and again when the clock starts over in the next
        /// experiment).
        origin: Mutex<Option<(Instant, u64)>>,
    }

    impl Live {
        /// Starts the server; an address that cannot be listened on is an
        /// error naming it.
        pub(crate) fn start(spec: &LiveSpec) -> Result<Live> {
            spec.validate()?;
            let context = Context::new();
            let server = WebSocketServer::new()
                .name(format!("affcore {}", env!("CARGO_PKG_VERSION")))
                .bind(spec.addr.host.clone(), spec.addr.port)
                .capabilities([Capability::Time])
                .context(&context)
                .start_blocking()
                .with_context(|| {
                    format!(
                        "live view: cannot listen on {}:{}",
                        spec.addr.host, spec.addr.port
                    )
                })?;
            Ok(Live {
                context,
                port: server.port(),
                server: Mutex::new(Some(server)),
                channels: Mutex::new(HashMap::new()),
                pace: spec.pace,
                origin: Mutex::new(None),
            })
        }

        /// The port it listens on.
        pub fn port(&self) -> u16 {
            self.port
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
