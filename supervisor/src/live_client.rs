//! A live-view client that subscribes to every channel and reads until the server closes: what
//! `platoon bench` puts beside a real-time run to measure what a viewer costs the platoon.

use std::net::{SocketAddr, TcpStream};
use std::time::Duration;
use tungstenite::Message;

/// What the client saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ClientCounts {
    /// Channels advertised (and subscribed to).
    pub channels: usize,
    /// Binary `messageData` frames received.
    pub messages: u64,
}

/// Why the client stopped before the server closed.
#[derive(Debug, thiserror::Error)]
pub enum LiveClientError {
    #[error("cannot connect to ws://{addr}: {source}")]
    Connect {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("ws://{addr}: {source}")]
    WebSocket {
        addr: SocketAddr,
        #[source]
        source: Box<tungstenite::Error>,
    },
}

/// Connects to the live view at `addr`, subscribes to every channel it advertises and reads
/// until the server closes the connection.
pub fn watch_everything(addr: SocketAddr) -> Result<ClientCounts, LiveClientError> {
    let ws_error = |source: tungstenite::Error| LiveClientError::WebSocket {
        addr,
        source: Box::new(source),
    };
    let mut ws = connect(addr)?;
    let mut counts = ClientCounts::default();
    loop {
        match ws.read() {
            Ok(Message::Text(text)) => {
                let Ok(op) = serde_json::from_str::<serde_json::Value>(&text) else {
                    continue;
                };
                if op["op"] == "advertise" {
                    let subscriptions: Vec<serde_json::Value> = op["channels"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .filter_map(|c| c["id"].as_u64())
                        .map(|id| serde_json::json!({ "id": id, "channelId": id }))
                        .collect();
                    counts.channels += subscriptions.len();
                    let subscribe =
                        serde_json::json!({ "op": "subscribe", "subscriptions": subscriptions });
                    ws.send(Message::text(subscribe.to_string()))
                        .map_err(ws_error)?;
                }
            }
            Ok(Message::Binary(_)) => counts.messages += 1,
            Ok(Message::Close(_)) => return Ok(counts),
            Ok(_) => {}
            Err(
                tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(
                    tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
                ),
            ) => return Ok(counts),
            Err(e) => return Err(ws_error(e)),
        }
    }
}

/// A WebSocket connection to the live view at `addr`, offering the Foxglove subprotocol.
fn connect(addr: SocketAddr) -> Result<tungstenite::WebSocket<TcpStream>, LiveClientError> {
    let ws_error = |source: tungstenite::Error| LiveClientError::WebSocket {
        addr,
        source: Box::new(source),
    };
    let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5))
        .map_err(|source| LiveClientError::Connect { addr, source })?;
    let mut request =
        tungstenite::client::IntoClientRequest::into_client_request(format!("ws://{addr}/"))
            .map_err(ws_error)?;
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static("foxglove.sdk.v1"),
    );
    let (ws, _) = tungstenite::client(request, stream).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => ws_error(e),
        tungstenite::HandshakeError::Interrupted(_) => ws_error(tungstenite::Error::Io(
            std::io::ErrorKind::WouldBlock.into(),
        )),
    })?;
    Ok(ws)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::live::{LiveRate, LiveServer};
    use platoon_recording::ChannelSpec;

    fn channel(topic: &str) -> ChannelSpec {
        ChannelSpec {
            topic: topic.into(),
            encoding: "json",
            schema_name: "t".into(),
            schema_encoding: "jsonschema",
            schema: "{}".into(),
        }
    }

    #[test]
    fn a_client_of_everything_gets_the_per_step_channels_at_the_display_rate_and_every_event() {
        let server = LiveServer::bind("127.0.0.1:0", LiveRate::Hz(50.0)).unwrap();
        let addr = server.addr();
        let mut tap = server.tap();
        tap.attach(&[channel("/plant/truth"), channel("/platoon/events")]);
        let client = std::thread::spawn(move || watch_everything(addr));
        // the client subscribed once the channels want messages
        while !(tap.wants(0) && tap.wants(1)) {
            std::thread::sleep(Duration::from_millis(1));
        }
        // 1,000 steps as fast as they come, each a truth message and an event
        let started = std::time::Instant::now();
        let (mut truth, mut events) = (0u64, 0u64);
        for k in 0..1000u64 {
            if tap.wants(0) {
                tap.message(0, k, b"{}");
                truth += 1;
            }
            if tap.wants(1) {
                tap.message(1, k, b"{}");
                events += 1;
            }
        }
        let elapsed = started.elapsed().as_secs_f64();
        // every event; truth at most once per 20 ms of the wall-clock time the steps took (a
        // rate limit, so the bound is the wall clock's: 1 + elapsed / 20 ms; a slow machine only
        // loosens it)
        assert_eq!(events, 1000);
        assert!(truth >= 1, "the first truth message goes out");
        assert!(
            truth as f64 <= 1.0 + elapsed * 50.0,
            "{truth} truth messages in {elapsed} s"
        );
        drop(tap);
        drop(server);
        let counts = client.join().unwrap().unwrap();
        assert_eq!(counts.channels, 2);
        assert!(counts.messages <= truth + events, "{counts:?}");
    }

    /// A raw client: connected, past `advertise`, then it sends `hostile`.
    fn hostile_client(addr: SocketAddr, hostile: Message) -> Result<(), tungstenite::Error> {
        let mut ws = connect(addr).unwrap();
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        loop {
            if let Message::Text(t) = ws.read()? {
                if t.contains("\"advertise\"") {
                    break;
                }
            }
        }
        ws.send(hostile)?;
        // the server drops it: the connection ends (a close or a reset), nothing else comes
        loop {
            match ws.read() {
                Ok(Message::Close(_)) => return Ok(()),
                Ok(Message::Binary(_)) => panic!("a dropped client got a message"),
                Ok(_) => {}
                Err(e) => return Err(e),
            }
        }
    }

    #[test]
    fn hostile_clients_are_dropped_and_a_good_one_is_served_beside_them() {
        let server = LiveServer::bind("127.0.0.1:0", LiveRate::Full).unwrap();
        let addr = server.addr();
        let mut tap = server.tap();
        tap.attach(&[channel("/plant/truth"), channel("/platoon/events")]);
        let hostile = [
            Message::text("garbage"),
            Message::text(r#"{"op": "launchMissiles"}"#),
            Message::text(r#"{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99}]}"#),
            Message::text(r#"{"op": "subscribe", "subscriptions": [{"id": 1}]}"#),
            Message::binary(vec![1u8, 2, 3]),
            Message::text("x".repeat(16 << 20)),
        ];
        let hostile: Vec<_> = hostile
            .into_iter()
            .map(|m| std::thread::spawn(move || hostile_client(addr, m)))
            .collect();
        for h in hostile {
            // dropped: closed or reset, never served (a panic in the client fails the join)
            let ended = h.join().expect("the hostile client saw no message");
            if let Err(e) = ended {
                assert!(
                    matches!(
                        e,
                        tungstenite::Error::ConnectionClosed
                            | tungstenite::Error::AlreadyClosed
                            | tungstenite::Error::Protocol(_)
                            | tungstenite::Error::Io(_)
                    ),
                    "{e}"
                );
            }
        }
        // none of them holds a subscription; a good client is served
        assert!(!tap.wants(0) && !tap.wants(1));
        let good = std::thread::spawn(move || watch_everything(addr));
        while !(tap.wants(0) && tap.wants(1)) {
            std::thread::sleep(Duration::from_millis(1));
        }
        for k in 0..100u64 {
            tap.message(0, k, b"{}");
            tap.message(1, k, b"{}");
        }
        // queued before the server closes, they all go out before the close
        drop(tap);
        drop(server);
        let counts = good.join().unwrap().unwrap();
        assert_eq!(
            counts,
            ClientCounts {
                channels: 2,
                messages: 200
            }
        );
    }
}
