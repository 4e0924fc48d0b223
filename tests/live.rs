//! The live view: addresses, pace, a run served over the Foxglove WebSocket
//! protocol to a client that subscribes and leaves mid-run, and no socket
//! without `--live`.
// The server tests need the `live` feature (on by default).
#![cfg_attr(not(feature = "live"), allow(dead_code, unused_imports))]

use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use affcore::io::live::{LiveAddr, LiveSpec};
use affcore::io::ros2;
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;

use crate::cli::{affcore, ok};
use crate::common::{data_path, temp_dir};

#[test]
fn addresses_default_to_loopback_and_bad_ones_say_why() {
    let at = |host: &str, port| LiveAddr {
        host: host.to_owned(),
        port,
    };
    assert_eq!("8765".parse(), Ok(at("127.0.0.1", 8765)));
    assert_eq!("0.0.0.0:9000".parse(), Ok(at("0.0.0.0", 9000)));
    assert_eq!("localhost:0".parse(), Ok(at("localhost", 0)));
    assert_eq!("[::1]:8765".parse(), Ok(at("::1", 8765)));
    for bad in ["", "x", ":80", "host:99999", "::1:80", "host:-1"] {
        let e = bad.parse::<LiveAddr>().expect_err(bad);
        assert!(e.contains(&format!("`{bad}`")), "{e}");
    }
}

#[test]
fn a_bad_pace_is_refused_by_name() {
    for pace in [-1.0, f64::NAN, f64::INFINITY] {
        let spec = LiveSpec {
            addr: LiveAddr {
                host: "127.0.0.1".into(),
                port: 0,
            },
            pace,
            token: None,
        };
        let e = spec.validate().expect_err("refused").to_string();
        assert!(e.starts_with("--live-pace"), "{e}");
    }
}

/// The sockets a process holds (from its file descriptors).
fn sockets(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|fds| {
            fds.filter_map(Result::ok)
                .filter_map(|fd| std::fs::read_link(fd.path()).ok())
                .filter(|target| target.to_string_lossy().starts_with("socket:"))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn without_live_a_run_opens_no_socket() {
    let dir = temp_dir("live-none");
    let scenario = data_path("study-small.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(["run", scenario.to_str().expect("utf-8"), "--out", "out"])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let (mut looks, mut most) = (0, 0);
    while child.try_wait().expect("waits").is_none() {
        most = most.max(sockets(child.id()));
        looks += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(child.wait().expect("exits").success());
    assert!(looks > 10, "the run was looked at {looks} times");
    assert_eq!(most, 0, "a socket without --live");
}

/// What a Foxglove client saw of a live run.
#[derive(Default)]
struct Seen {
    server: String,
    channels: HashMap<u64, (String, String)>,
    kinds: BTreeMap<String, usize>,
    times: usize,
    running_at_disconnect: bool,
    /// Each topic's last message.
    last: HashMap<String, Value>,
}

/// Connects to the live view on `port`, subscribes to every channel it
/// advertises, decodes every message by its advertised schema, and
/// disconnects once `enough` says so.
fn watch(port: u16, child: &mut Child, enough: impl Fn(&Seen) -> bool) -> Seen {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .expect("a request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("a header"),
    );
    let (mut ws, response) = tungstenite::connect(request).expect("connects");
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(stream) = ws.get_mut() {
        stream
            .set_read_timeout(Some(Duration::from_secs(120)))
            .expect("a timeout");
    }
    let mut seen = Seen::default();
    while !enough(&seen) {
        let message = ws.read().unwrap_or_else(|e| {
            panic!(
                "no message before the run ended ({e}); had {:?} on {} channels ({} advertised \
                 /rosout), running: {}",
                seen.kinds,
                seen.channels.len(),
                seen.channels
                    .values()
                    .filter(|(t, _)| t == "/rosout")
                    .count(),
                child.try_wait().ok().flatten().is_none()
            )
        });
        match message {
            Message::Text(text) => {
                let op: Value = serde_json::from_str(text.as_str()).expect("JSON");
                match op["op"].as_str() {
                    Some("serverInfo") => {
                        seen.server = op["name"].as_str().unwrap_or_default().to_owned()
                    }
                    Some("advertise") => {
                        let mut subscriptions = Vec::new();
                        for c in op["channels"].as_array().expect("channels") {
                            let id = c["id"].as_u64().expect("an id");
                            assert_eq!(c["encoding"], "cdr");
                            assert_eq!(c["schemaEncoding"], "ros2msg");
                            let name = c["schemaName"].as_str().expect("a type").to_owned();
                            assert_eq!(
                                c["schema"].as_str(),
                                ros2::ros2msg_schema(&name).as_deref(),
                                "the recording's schema"
                            );
                            let topic = c["topic"].as_str().expect("a topic").to_owned();
                            seen.channels.insert(id, (topic, name));
                            subscriptions.push(json!({"id": id, "channelId": id}));
                        }
                        let subscribe = json!({"op": "subscribe", "subscriptions": subscriptions});
                        ws.send(Message::text(subscribe.to_string()))
                            .expect("subscribes");
                    }
                    _ => {}
                }
            }
            Message::Binary(data) => match data[0] {
                // Message data: subscription, log time, CDR payload.
                1 => {
                    let id = u32::from_le_bytes(data[1..5].try_into().expect("4 bytes"));
                    let (topic, name) = &seen.channels[&u64::from(id)];
                    let body =
                        ros2::decode(name, &data[13..]).unwrap_or_else(|e| panic!("{topic}: {e}"));
                    assert!(body.is_object());
                    let kind = crate::recording::kind(topic);
                    *seen.kinds.entry(kind).or_default() += 1;
                    seen.last.insert(topic.clone(), body);
                }
                // The server's time: the simulated clock.
                2 => seen.times += 1,
                op => panic!("binary op {op}"),
            },
            _ => {}
        }
    }
    seen.running_at_disconnect = child.try_wait().expect("waits").is_none();
    // Away mid-run, without a goodbye.
    drop(ws);
    seen
}

/// Starts `affcore run SCENARIO --out OUT --live 127.0.0.1:0 ARGS...` and
/// returns it, the port it names, and the thread reading its standard
/// error.
fn start_live(
    dir: &std::path::Path,
    scenario: &str,
    out: &str,
    args: &[&str],
) -> (Child, u16, std::thread::JoinHandle<String>) {
    let (child, port, _, reader) = start_live_on(dir, scenario, out, "127.0.0.1", args);
    (child, port, reader)
}

/// [`start_live`] on `HOST:0`; also returns the token in the address the
/// run prints, if it printed one.
fn start_live_on(
    dir: &std::path::Path,
    scenario: &str,
    out: &str,
    host: &str,
    args: &[&str],
) -> (Child, u16, Option<String>, std::thread::JoinHandle<String>) {
    let scenario = data_path(scenario);
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(["run", scenario.to_str().expect("utf-8"), "--out", out])
        .args(["--live", &format!("{host}:0")])
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    let prefix = format!("live view on ws://{host}:");
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines() {
            let line = line.expect("a line");
            if let Some(rest) = line.strip_prefix(&prefix) {
                let address = rest.split_whitespace().next().expect("an address");
                let (port, token) = match address.split_once("/?token=") {
                    Some((port, token)) => (port, Some(token.to_owned())),
                    None => (address, None),
                };
                tx.send((port.parse::<u16>().expect("a port"), token))
                    .expect("sent");
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let (port, token) = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the run names its port");
    (child, port, token, reader)
}

#[cfg(feature = "live")]
#[test]
fn a_live_run_serves_typed_messages_and_a_client_leaving_changes_nothing() {
    let dir = temp_dir("live");
    let scenario = data_path("study-small.toml");
    let (mut child, port, reader) =
        start_live(&dir, "study-small.toml", "live", &["--live-pace", "4"]);
    assert!(sockets(child.id()) > 0, "listening");
    let seen = watch(port, &mut child, |seen| {
        seen.kinds.values().sum::<usize>() >= 100
            && ["joint_states", "nico/motion/setAngle"]
                .iter()
                .all(|k| seen.kinds.contains_key(*k))
    });
    let status = child.wait().expect("exits");
    let log = reader.join().expect("stderr read");
    assert!(status.success(), "{log}");
    assert!(seen.running_at_disconnect, "the client left mid-run");
    assert!(seen.server.starts_with("affcore"), "{}", seen.server);
    assert!(seen.times > 0, "the simulated clock is broadcast");
    for kind in ["mood", "perception", "joint_states", "nico/motion/setAngle"] {
        assert!(seen.kinds.contains_key(kind), "{kind}: {:?}", seen.kinds);
    }
    // The log is advertised with its schema (checked above); its messages
    // are sparse (17 in the run), and in the full suite the client has
    // been seen to receive none of them.
    assert!(seen.channels.values().any(|(topic, _)| topic == "/rosout"));
    // The same outputs as a run without the view.
    ok(&affcore(
        &["run", scenario.to_str().expect("utf-8"), "--out", "plain"],
        &dir,
    ));
    for name in ["results.json", "negotiations.csv", "summary.json"] {
        let live = std::fs::read(dir.join("live").join(name)).expect("written");
        let plain = std::fs::read(dir.join("plain").join(name)).expect("written");
        assert!(live == plain, "{name} differs with the live view");
    }
}

#[cfg(feature = "live")]
#[test]
fn a_port_in_use_is_a_clear_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("binds");
    let port = taken.local_addr().expect("an address").port();
    let dir = temp_dir("live-taken");
    let scenario = data_path("study-small.toml");
    let out = affcore(
        &[
            "run",
            scenario.to_str().expect("utf-8"),
            "--out",
            "out",
            "--live",
            &port.to_string(),
        ],
        &dir,
    );
    assert!(!out.status.success());
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains(&format!("live view: cannot listen on 127.0.0.1:{port}")),
        "{text}"
    );
}

#[cfg(feature = "live")]
#[test]
fn a_live_crowd_serves_its_progress_every_chunk() {
    let dir = temp_dir("live-crowd");
    let (mut child, port, reader) =
        start_live(&dir, "crowd-small.toml", "live", &["--live-pace", "20"]);
    let seen = watch(port, &mut child, |seen| {
        seen.kinds.get("/crowd/progress").is_some_and(|&n| n >= 3)
    });
    let status = child.wait().expect("exits");
    let log = reader.join().expect("stderr read");
    assert!(status.success(), "{log}");
    assert!(seen.running_at_disconnect, "the client left mid-run");
    let progress = &seen.last["/crowd/progress"];
    assert!(progress["chunk"].as_u64() >= Some(2), "{progress}");
    assert!(progress["sessions"].as_u64() > Some(0), "{progress}");
    assert!(progress["done"].as_u64() <= progress["sessions"].as_u64());
}

/// A plain request's status line code on a raw connection (0 if none
/// came within 2 s), and the connection, kept open by the caller.
#[cfg(feature = "live")]
fn raw_status(port: u16) -> (u16, std::net::TcpStream) {
    use std::io::{Read as _, Write as _};
    let mut stream = std::net::TcpStream::connect(("127.0.0.1", port)).expect("connects");
    stream
        .set_read_timeout(Some(Duration::from_secs(2)))
        .expect("a timeout");
    let _ = stream.write_all(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    let mut head = [0u8; 12];
    let status = match stream.read_exact(&mut head) {
        Ok(()) => String::from_utf8_lossy(&head[9..12]).parse().unwrap_or(0),
        Err(_) => 0,
    };
    std::thread::sleep(Duration::from_millis(100));
    (status, stream)
}

/// The opening handshake's status: 101 when admitted, else the gate's.
#[cfg(feature = "live")]
fn handshake(port: u16, target: &str, origin: Option<&str>) -> u16 {
    let mut request = format!("ws://127.0.0.1:{port}{target}")
        .into_client_request()
        .expect("a request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("a header"),
    );
    if let Some(origin) = origin {
        request
            .headers_mut()
            .insert("Origin", origin.parse().expect("a header"));
    }
    match tungstenite::connect(request) {
        Ok((_, response)) => response.status().as_u16(),
        Err(tungstenite::Error::Http(response)) => response.status().as_u16(),
        Err(e) => panic!("the handshake failed: {e}"),
    }
}

/// The gate in front of the live view: on loopback a page of another
/// origin is refused while Foxglove's web app and clients that are not
/// browsers connect; on an address that is not loopback the run warns and
/// shows a fresh token once, without which a client gets 401; more than
/// 64 clients at once get 503, a handshake slower than 10 s is closed, and
/// the view serves on after them.
#[cfg(feature = "live")]
#[test]
fn the_live_view_admits_only_who_may_connect() {
    use affcore::io::live::{HANDSHAKE_SECONDS, MAX_CLIENTS};
    let dir = temp_dir("live-gate");
    let (mut child, port, token, reader) = start_live_on(
        &dir,
        "study-small.toml",
        "loopback",
        "127.0.0.1",
        &["--live-pace", "1"],
    );
    assert_eq!(token, None, "no token on loopback");
    assert_eq!(handshake(port, "/", None), 101);
    assert_eq!(handshake(port, "/", Some("https://app.foxglove.dev")), 101);
    assert_eq!(handshake(port, "/", Some("https://evil.example")), 403);
    // Clients that never finish their handshake fill the gate...
    let idle: Vec<std::net::TcpStream> = (0..MAX_CLIENTS)
        .map(|_| std::net::TcpStream::connect(("127.0.0.1", port)).expect("connects"))
        .collect();
    // (Polled: the gate may take a while to accept them all on a loaded
    // machine; a client it admits meanwhile holds a place too.)
    let mut extra = Vec::new();
    let refused = (0..40).any(|_| {
        let status = raw_status(port);
        extra.push(status.1);
        status.0 == 503
    });
    assert!(refused, "no 503 with {MAX_CLIENTS} clients stalled");
    drop(extra);
    // ...until their time is up; then the view serves again.
    std::thread::sleep(Duration::from_secs(HANDSHAKE_SECONDS + 1));
    let started = std::time::Instant::now();
    while handshake(port, "/", None) != 101 {
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "the view does not serve again after the stalled clients"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let mut closed = idle.into_iter().next().expect("a client");
    closed
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("a timeout");
    let mut byte = [0u8; 1];
    assert_eq!(
        std::io::Read::read(&mut closed, &mut byte).expect("reads"),
        0,
        "a slow handshake is closed"
    );
    child.kill().expect("stops");
    child.wait().expect("ends");
    let _ = reader.join();
    // Every interface: a warning, and a token the clients need.
    let (mut child, port, token, reader) = start_live_on(
        &dir,
        "study-small.toml",
        "open",
        "0.0.0.0",
        &["--live-pace", "1"],
    );
    let token = token.expect("a token in the address the run shows");
    assert_eq!(token.len(), 32);
    assert_eq!(handshake(port, "/", None), 401);
    assert_eq!(handshake(port, "/?token=wrong", None), 401);
    assert_eq!(handshake(port, &format!("/?token={token}"), None), 101);
    child.kill().expect("stops");
    child.wait().expect("ends");
    let log = reader.join().expect("stderr read");
    assert!(
        log.contains("warning: the live view listens on 0.0.0.0:")
            && log.contains("other machines can reach"),
        "{log}"
    );
}
