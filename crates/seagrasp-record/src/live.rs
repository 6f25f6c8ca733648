//! A live feed without a file (`seagrasp experiment … --live`): JSON records on a Foxglove
//! WebSocket server (the `foxglove` crate's, feature `live`) as a run produces them, with
//! `/live/wall_clock` beside each so a client can measure its latency.

use crate::RecordError;
use serde::Serialize;

/// A Foxglove WebSocket server publishing JSON records, one channel per topic.
pub struct LiveFeed {
    #[cfg(feature = "live")]
    inner: Inner,
}

#[cfg(feature = "live")]
struct Inner {
    handle: Option<foxglove::WebSocketServerHandle>,
    subscriptions: std::sync::Arc<crate::Subscriptions>,
    ctx: std::sync::Arc<foxglove::Context>,
    channels:
        std::sync::Mutex<std::collections::BTreeMap<String, std::sync::Arc<foxglove::RawChannel>>>,
}

impl std::fmt::Debug for LiveFeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveFeed").finish_non_exhaustive()
    }
}

impl LiveFeed {
    /// Starts the server at `host:port` (port 0: any free one) with a JSON channel per topic of
    /// `topics` (and the wall clock); returns it and the bound port.
    ///
    /// # Errors
    /// [`RecordError::Live`] when it cannot bind, or when this build has no live view (the
    /// `live` feature).
    pub fn serve(host: &str, port: u16, topics: &[&str]) -> Result<(Self, u16), RecordError> {
        #[cfg(feature = "live")]
        {
            let ctx = foxglove::Context::new();
            let subscriptions = std::sync::Arc::new(crate::Subscriptions::default());
            let handle = foxglove::WebSocketServer::new()
                .name("seagrasp")
                .bind(host, port)
                .listener(subscriptions.clone())
                .context(&ctx)
                .start_blocking()
                .map_err(|e| RecordError::Live {
                    addr: format!("{host}:{port}"),
                    source: Box::new(e),
                })?;
            let port = handle.port();
            let feed = Self {
                inner: Inner {
                    handle: Some(handle),
                    subscriptions,
                    ctx,
                    channels: std::sync::Mutex::new(Default::default()),
                },
            };
            // Channels made now are advertised to a client as it connects.
            for t in topics.iter().chain(&[crate::LIVE_CLOCK_TOPIC]) {
                feed.channel(t).map_err(|e| RecordError::Live {
                    addr: (*t).to_owned(),
                    source: Box::new(e),
                })?;
            }
            Ok((feed, port))
        }
        #[cfg(not(feature = "live"))]
        Err(RecordError::Live {
            addr: format!("{host}:{port} ({} topics)", topics.len()),
            source: "this build has no live view: cargo build --release --features live".into(),
        })
    }

    /// Whether a client has subscribed to every channel.
    pub fn ready(&self) -> bool {
        #[cfg(feature = "live")]
        {
            let n = self
                .inner
                .channels
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .len();
            self.inner.subscriptions.count() >= n
        }
        #[cfg(not(feature = "live"))]
        false
    }

    /// Publishes `value` as JSON on `topic` at log time `t_ns`, and the wall clock on
    /// `/live/wall_clock`.
    ///
    /// # Errors
    /// [`RecordError::Live`] when `value` cannot be serialised or a channel cannot be made.
    pub fn json(&self, topic: &str, t_ns: u64, value: &impl Serialize) -> Result<(), RecordError> {
        #[cfg(feature = "live")]
        {
            let err = |e: Box<dyn std::error::Error + Send + Sync>| RecordError::Live {
                addr: topic.to_owned(),
                source: e,
            };
            let payload = serde_json::to_vec(value).map_err(|e| err(Box::new(e)))?;
            let wall = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            let clock = format!(r#"{{"t_s":{},"wall_unix_ns":{wall}}}"#, t_ns as f64 * 1e-9);
            for (topic, bytes) in [
                (topic, payload),
                (crate::LIVE_CLOCK_TOPIC, clock.into_bytes()),
            ] {
                let ch = self.channel(topic).map_err(|e| err(Box::new(e)))?;
                ch.log_with_meta(&bytes, foxglove::PartialMetadata::with_log_time(t_ns));
            }
            Ok(())
        }
        #[cfg(not(feature = "live"))]
        {
            let _ = (topic, t_ns, value);
            Ok(())
        }
    }

    #[cfg(feature = "live")]
    fn channel(
        &self,
        topic: &str,
    ) -> Result<std::sync::Arc<foxglove::RawChannel>, foxglove::FoxgloveError> {
        let mut map = self
            .inner
            .channels
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(c) = map.get(topic) {
            return Ok(c.clone());
        }
        let c = self
            .inner
            .ctx
            .channel_builder(topic)
            .message_encoding("json")
            .build_raw()?;
        map.insert(topic.to_owned(), c.clone());
        Ok(c)
    }
}

impl Drop for LiveFeed {
    fn drop(&mut self) {
        #[cfg(feature = "live")]
        if let Some(h) = self.inner.handle.take() {
            crate::linger(&h);
            h.stop().wait_blocking();
        }
    }
}
