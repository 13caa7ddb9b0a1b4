//! The live view (`platoon run --live [ADDR]`): the running platoon served to Foxglove over its
//! WebSocket protocol, on the same topics and with the same schemas as the recording.
//!
//! The server speaks the JSON-and-binary framing of Foxglove's WebSocket protocol under either
//! subprotocol name a client offers (`foxglove.sdk.v1`, or the older `foxglove.websocket.v1`):
//! on connecting, a client gets `serverInfo` and `advertise` (every channel with its encoding and
//! schema, as in the recording: JSON with JSON Schemas, or CDR with `ros2msg` schema text); it
//! sends `subscribe` / `unsubscribe`; each message of a subscribed channel comes as a binary
//! frame: opcode 1, the subscription id (u32, little endian), the log time in ns (u64), then the
//! payload, the same bytes the recording holds.
//!
//! A [`LiveServer`] is bound before the run starts (a bad address or a port in use is bad input)
//! and handed to the recorder as a [`Tap`]. Nothing about it can slow the run much or change the
//! recording: a display needs tens of frames a second, not the platoon's thousand steps, so each
//! per-step channel goes out at the display rate ([`LiveRate`], `--live-rate`, default
//! [`DEFAULT_RATE_HZ`] Hz of wall-clock time: the newest message of a channel once its period
//! has passed; the events and the log go out whole); a message is encoded only when a client
//! subscribed to its channel and the channel is due, once whatever the number of clients (the
//! clients share its bytes; each client's own thread frames and sends them); and each client
//! has a bounded queue that drops messages when the client falls behind (the count of dropped
//! messages goes to the log when the client leaves).

use platoon_recording::{ChannelSpec, Tap};
use std::collections::HashMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::HeaderValue;
use tungstenite::Message;

/// The address `--live` serves on without one.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// The subprotocols the server accepts, in order of preference.
const SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.websocket.v1"];
/// Messages queued per client before it drops the newest.
const CLIENT_QUEUE: usize = 8192;
/// The largest message a client may send [bytes]: its ops are small JSON texts.
const MAX_CLIENT_MESSAGE: usize = 1 << 20;
/// The display rate of `--live` without `--live-rate` [Hz].
pub const DEFAULT_RATE_HZ: f64 = 50.0;
/// Channels that go out whole at any rate: they are sparse, and a missed event is lost.
const WHOLE_TOPICS: [&str; 2] = ["/platoon/events", "/log"];

/// How often each per-step channel goes to the clients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LiveRate {
    /// Every message.
    Full,
    /// At most this many messages per channel per second of wall-clock time.
    Hz(f64),
}

impl LiveRate {
    /// `--live-rate HZ|full`: a rate > 0 and at most 1e6 Hz, or `full`.
    pub fn parse(s: &str) -> Result<LiveRate, String> {
        if s == "full" {
            return Ok(LiveRate::Full);
        }
        match s.parse::<f64>() {
            Ok(hz) if hz.is_finite() && hz > 0.0 && hz <= 1e6 => Ok(LiveRate::Hz(hz)),
            _ => Err(format!(
                "expected a rate in Hz (> 0, at most 1e6) or `full`, got `{s}`"
            )),
        }
    }

    /// The least time between two messages of a channel [ns] (0: every message).
    fn period_ns(self) -> u64 {
        match self {
            LiveRate::Full => 0,
            LiveRate::Hz(hz) => (1e9 / hz).round() as u64,
        }
    }
}
/// How often a client's thread looks at its socket for messages from the client.
const POLL: Duration = Duration::from_millis(5);

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("--live `{addr}`: expected HOST:PORT, e.g. 127.0.0.1:8765 ({reason})")]
    Address {
        addr: String,
        #[source]
        reason: AddressError,
    },
    #[error("--live `{addr}`: cannot listen there: {source}")]
    Bind {
        addr: String,
        #[source]
        source: std::io::Error,
    },
}

/// Why `--live ADDR` names no address to listen on.
#[derive(Debug, thiserror::Error)]
pub enum AddressError {
    #[error(transparent)]
    Resolve(std::io::Error),
    #[error("it names no address")]
    NoAddress,
}

/// What the server and its client threads share.
struct Shared {
    channels: RwLock<Vec<ChannelSpec>>,
    /// Subscriptions per channel, over every client.
    subscribed: RwLock<Vec<AtomicU32>>,
    /// Per channel: when its next message is due [ns since `started`]; `u64::MAX` for a channel
    /// that goes out whole.
    due: RwLock<Vec<AtomicU64>>,
    /// The least time between two messages of a per-step channel [ns].
    period_ns: u64,
    started: Instant,
    clients: Mutex<Vec<Client>>,
    next_client: AtomicU64,
    closing: AtomicBool,
}

/// One connected client, as the tap sees it.
struct Client {
    id: u64,
    /// channel -> subscription id
    subscriptions: Arc<Mutex<HashMap<usize, u32>>>,
    queue: SyncSender<Outgoing>,
    dropped: Arc<AtomicU64>,
}

/// A message on its way to one client: its subscription, log time and the shared bytes.
struct Outgoing {
    subscription: u32,
    log_time_ns: u64,
    data: Arc<[u8]>,
}

impl Outgoing {
    /// The binary `messageData` frame: opcode 1, subscription id, log time, payload.
    fn frame(&self) -> Vec<u8> {
        let mut frame = Vec::with_capacity(13 + self.data.len());
        frame.push(1u8);
        frame.extend_from_slice(&self.subscription.to_le_bytes());
        frame.extend_from_slice(&self.log_time_ns.to_le_bytes());
        frame.extend_from_slice(&self.data);
        frame
    }
}

/// A bound live-view server (see the module docs).
pub struct LiveServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
}

impl LiveServer {
    /// Listens on `addr` (HOST:PORT; port 0 picks a free one) and accepts clients from now on;
    /// each per-step channel goes out at `rate`.
    pub fn bind(addr: &str, rate: LiveRate) -> Result<LiveServer, LiveError> {
        let bad = |reason: AddressError| LiveError::Address {
            addr: addr.to_string(),
            reason,
        };
        let resolved = addr
            .to_socket_addrs()
            .map_err(|e| bad(AddressError::Resolve(e)))?
            .next()
            .ok_or_else(|| bad(AddressError::NoAddress))?;
        let listener = TcpListener::bind(resolved).map_err(|source| LiveError::Bind {
            addr: addr.to_string(),
            source,
        })?;
        let local = listener.local_addr().map_err(|source| LiveError::Bind {
            addr: addr.to_string(),
            source,
        })?;
        let shared = Arc::new(Shared {
            channels: RwLock::new(Vec::new()),
            subscribed: RwLock::new(Vec::new()),
            due: RwLock::new(Vec::new()),
            period_ns: rate.period_ns(),
            started: Instant::now(),
            clients: Mutex::new(Vec::new()),
            next_client: AtomicU64::new(1),
            closing: AtomicBool::new(false),
        });
        let accepting = shared.clone();
        std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || accept_loop(listener, accepting))
            .map_err(|source| LiveError::Bind {
                addr: addr.to_string(),
                source,
            })?;
        Ok(LiveServer {
            shared,
            addr: local,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The tap to give the recorder.
    pub fn tap(&self) -> Box<dyn Tap> {
        Box::new(LiveTap {
            shared: self.shared.clone(),
        })
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shared.closing.store(true, Ordering::SeqCst);
        // wake the accept loop
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(100));
    }
}

/// The server as the recorder's tap.
struct LiveTap {
    shared: Arc<Shared>,
}

impl Tap for LiveTap {
    fn attach(&mut self, channels: &[ChannelSpec]) {
        *self.shared.subscribed.write().expect("not poisoned") =
            channels.iter().map(|_| AtomicU32::new(0)).collect();
        *self.shared.due.write().expect("not poisoned") = channels
            .iter()
            .map(|c| {
                let whole = self.shared.period_ns == 0 || WHOLE_TOPICS.contains(&c.topic.as_str());
                AtomicU64::new(if whole { u64::MAX } else { 0 })
            })
            .collect();
        *self.shared.channels.write().expect("not poisoned") = channels.to_vec();
    }

    fn wants(&self, chan: usize) -> bool {
        let subscribed = self
            .shared
            .subscribed
            .read()
            .expect("not poisoned")
            .get(chan)
            .is_some_and(|n| n.load(Ordering::Relaxed) > 0);
        subscribed && self.is_due(chan)
    }

    fn message(&mut self, chan: usize, log_time_ns: u64, data: &[u8]) {
        if let Some(due) = self.shared.due.read().expect("not poisoned").get(chan) {
            if due.load(Ordering::Relaxed) != u64::MAX {
                due.store(self.now_ns() + self.shared.period_ns, Ordering::Relaxed);
            }
        }
        // the bytes once, shared by every client
        let data: Arc<[u8]> = Arc::from(data);
        let clients = self.shared.clients.lock().expect("not poisoned");
        for c in clients.iter() {
            let Some(&subscription) = c.subscriptions.lock().expect("not poisoned").get(&chan)
            else {
                continue;
            };
            let message = Outgoing {
                subscription,
                log_time_ns,
                data: data.clone(),
            };
            match c.queue.try_send(message) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => {
                    c.dropped.fetch_add(1, Ordering::Relaxed);
                }
                Err(TrySendError::Disconnected(_)) => {}
            }
        }
    }
}

impl LiveTap {
    fn now_ns(&self) -> u64 {
        self.shared.started.elapsed().as_nanos() as u64
    }

    /// True when channel `chan` goes out whole or its period has passed since its last message.
    fn is_due(&self, chan: usize) -> bool {
        match self.shared.due.read().expect("not poisoned").get(chan) {
            Some(due) => match due.load(Ordering::Relaxed) {
                u64::MAX => true,
                at => self.now_ns() >= at,
            },
            None => false,
        }
    }
}

fn accept_loop(listener: TcpListener, shared: Arc<Shared>) {
    for stream in listener.incoming() {
        if shared.closing.load(Ordering::SeqCst) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let shared = shared.clone();
        let _ = std::thread::Builder::new()
            .name("live-client".into())
            .spawn(move || {
                if let Err(e) = serve(stream, &shared) {
                    tracing::warn!("live view: dropped a client: {e}");
                }
            });
    }
}

/// Picks the subprotocol among those the client offers.
fn negotiate(request: &Request, mut response: Response) -> Result<Response, ErrorResponse> {
    let offered: Vec<String> = request
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(',').map(|p| p.trim().to_string()))
        .collect();
    if let Some(p) = SUBPROTOCOLS
        .iter()
        .find(|p| offered.iter().any(|o| o == *p))
    {
        response
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", HeaderValue::from_static(p));
    }
    Ok(response)
}

/// One client's session: handshake, serverInfo, advertise, then its subscriptions and its
/// queue of messages until it leaves or the run ends.
fn serve(stream: TcpStream, shared: &Shared) -> Result<(), Box<dyn std::error::Error>> {
    stream.set_nodelay(true)?;
    // a client sends small JSON ops: a frame or message beyond MAX_CLIENT_MESSAGE drops it
    let config = tungstenite::protocol::WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE));
    let mut ws = tungstenite::accept_hdr_with_config(stream, negotiate, Some(config))?;
    let id = shared.next_client.fetch_add(1, Ordering::Relaxed);
    let info = serde_json::json!({
        "op": "serverInfo",
        "name": "platoon",
        "capabilities": [],
        "supportedEncodings": ["json"],
        "metadata": {},
        "sessionId": format!("{}-{id}", std::process::id()),
    });
    ws.send(Message::text(info.to_string()))?;
    // the channels are there once the recorder attached the tap
    while shared.channels.read().expect("not poisoned").is_empty() {
        if shared.closing.load(Ordering::SeqCst) {
            return Ok(());
        }
        std::thread::sleep(POLL);
    }
    let advertise = {
        let channels = shared.channels.read().expect("not poisoned");
        let list: Vec<serde_json::Value> = channels
            .iter()
            .enumerate()
            .map(|(i, c)| {
                serde_json::json!({
                    "id": i + 1,
                    "topic": c.topic,
                    "encoding": c.encoding,
                    "schemaName": c.schema_name,
                    "schema": c.schema,
                    "schemaEncoding": c.schema_encoding,
                })
            })
            .collect();
        serde_json::json!({ "op": "advertise", "channels": list })
    };
    ws.send(Message::text(advertise.to_string()))?;

    let (queue, outgoing): (SyncSender<Outgoing>, Receiver<Outgoing>) = sync_channel(CLIENT_QUEUE);
    let subscriptions = Arc::new(Mutex::new(HashMap::new()));
    let dropped = Arc::new(AtomicU64::new(0));
    shared.clients.lock().expect("not poisoned").push(Client {
        id,
        subscriptions: subscriptions.clone(),
        queue,
        dropped: dropped.clone(),
    });
    ws.get_ref().set_read_timeout(Some(POLL))?;
    let result = session(&mut ws, shared, &subscriptions, &outgoing);
    // leave: the tap stops sending to this client, and its subscriptions no longer count
    shared
        .clients
        .lock()
        .expect("not poisoned")
        .retain(|c| c.id != id);
    let counters = shared.subscribed.read().expect("not poisoned");
    for chan in subscriptions.lock().expect("not poisoned").keys() {
        if let Some(n) = counters.get(*chan) {
            n.fetch_sub(1, Ordering::Relaxed);
        }
    }
    let lost = dropped.load(Ordering::Relaxed);
    if lost > 0 {
        tracing::warn!("live view: a slow client missed {lost} messages");
    }
    result
}

fn session(
    ws: &mut tungstenite::WebSocket<TcpStream>,
    shared: &Shared,
    subscriptions: &Mutex<HashMap<usize, u32>>,
    outgoing: &Receiver<Outgoing>,
) -> Result<(), Box<dyn std::error::Error>> {
    loop {
        if shared.closing.load(Ordering::SeqCst) {
            // what was queued before the run ended goes out, then the close
            while let Ok(message) = outgoing.try_recv() {
                ws.write(Message::binary(message.frame()))?;
            }
            let _ = ws.close(None);
            let _ = ws.flush();
            return Ok(());
        }
        match ws.read() {
            Ok(Message::Text(text)) => handle_op(&text, shared, subscriptions)?,
            Ok(Message::Close(_)) => return Ok(()),
            // the server offers no client capabilities: a client's binary frame is a breach
            Ok(Message::Binary(_)) => return Err("it sent a binary frame".into()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(e) => return Err(e.into()),
        }
        let mut sent = false;
        while let Ok(message) = outgoing.try_recv() {
            ws.write(Message::binary(message.frame()))?;
            sent = true;
        }
        if sent {
            ws.flush()?;
        }
    }
}

/// `subscribe` and `unsubscribe` of a client; anything else (not JSON, another op, a channel
/// that does not exist, a subscription without ids) is a breach that drops the client.
fn handle_op(
    text: &str,
    shared: &Shared,
    subscriptions: &Mutex<HashMap<usize, u32>>,
) -> Result<(), String> {
    let op = serde_json::from_str::<serde_json::Value>(text)
        .map_err(|e| format!("it sent text that is not JSON ({e})"))?;
    let counters = shared.subscribed.read().expect("not poisoned");
    let mut subs = subscriptions.lock().expect("not poisoned");
    match op["op"].as_str() {
        Some("subscribe") => {
            for s in op["subscriptions"].as_array().into_iter().flatten() {
                let (Some(sub), Some(channel)) = (s["id"].as_u64(), s["channelId"].as_u64()) else {
                    return Err(format!("a subscription without `id` and `channelId`: {s}"));
                };
                let chan = (channel as usize).wrapping_sub(1);
                if chan >= counters.len() {
                    return Err(format!(
                        "it subscribed to channel {channel}, which does not exist"
                    ));
                }
                let sub = u32::try_from(sub)
                    .map_err(|_| format!("subscription id {sub} is not a u32"))?;
                if subs.insert(chan, sub).is_none() {
                    counters[chan].fetch_add(1, Ordering::Relaxed);
                }
            }
            Ok(())
        }
        Some("unsubscribe") => {
            for sub in op["subscriptionIds"].as_array().into_iter().flatten() {
                let Some(sub) = sub.as_u64() else {
                    return Err(format!("a subscription id that is not a number: {sub}"));
                };
                let chans: Vec<usize> = subs
                    .iter()
                    .filter(|(_, s)| u64::from(**s) == sub)
                    .map(|(c, _)| *c)
                    .collect();
                for chan in chans {
                    subs.remove(&chan);
                    counters[chan].fetch_sub(1, Ordering::Relaxed);
                }
            }
            Ok(())
        }
        other => Err(format!("unknown op {other:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_address_and_a_port_in_use_are_named() {
        let e = LiveServer::bind("nowhere", LiveRate::Full)
            .err()
            .expect("not an address");
        assert!(e.to_string().contains("--live `nowhere`"), "{e}");
        let first = LiveServer::bind("127.0.0.1:0", LiveRate::Full).unwrap();
        let taken = first.addr().to_string();
        let e = LiveServer::bind(&taken, LiveRate::Full)
            .err()
            .expect("in use");
        assert!(e.to_string().contains(&taken), "{e}");
        assert!(e.to_string().contains("cannot listen"), "{e}");
    }
}
