//! A gate in front of a server that others may reach: it takes the TCP
//! connections on the address the user asked for, reads each request's
//! head (HTTP/1.1, as a WebSocket's opening handshake is) within a time
//! and size limit, checks who is there, and passes what it admits to the
//! server behind it on a loopback port, byte for byte both ways.
//!
//! - **Who**: with a token, the request must carry it (`?token=...` in its
//!   target, or `Authorization: Bearer ...`), compared in constant time
//!   ([`crate::io::token`]);
//!   else 401.
//! - **Which page**: a browser names the page that opens the connection in
//!   `Origin`; one not in the allowed list is refused with 403, so that a
//!   web page in the user's browser cannot reach a server on 127.0.0.1. A
//!   client that is not a browser sends none and is let through.
//! - **How many, how slow**: at most [`GateRules::max_connections`] at once
//!   (more get 503), and a head must arrive whole within
//!   [`GateRules::head_timeout`] and [`HEAD_LIMIT`] bytes (else the
//!   connection is closed, or 431).
//! - **Whatever a client does**, the gate goes on serving the others: a
//!   failed accept (out of file descriptors) waits a moment and accepts
//!   again.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

use crate::io::token::constant_time_eq;

/// The most bytes a request's head may have.
pub const HEAD_LIMIT: usize = 16 * 1024;

/// What the gate admits.
#[derive(Clone, Debug)]
pub struct GateRules {
    /// The token a request must carry (none: no token is asked for).
    pub token: Option<String>,
    /// The `Origin` values a browser's request may have.
    pub origins: Vec<String>,
    /// Connections open at once.
    pub max_connections: usize,
    /// The time a request's head may take to arrive.
    pub head_timeout: Duration,
}

/// Why a request is refused: its status line and what the body says.
#[derive(Debug, PartialEq, Eq)]
pub struct Refusal {
    /// `401 Unauthorized` and the like.
    pub status: &'static str,
    /// The reason, for the client.
    pub reason: String,
}

/// Checks a request's head against the rules.
pub fn admit(head: &[u8], rules: &GateRules) -> Result<(), Refusal> {
    let mut headers = [httparse::EMPTY_HEADER; 64];
    let mut request = httparse::Request::new(&mut headers);
    let bad = |reason: String| Refusal {
        status: "400 Bad Request",
        reason,
    };
    match request.parse(head) {
        Ok(httparse::Status::Complete(_)) => {}
        Ok(httparse::Status::Partial) => return Err(bad("an incomplete request".to_owned())),
        Err(e) => return Err(bad(format!("not an HTTP request ({e})"))),
    }
    let header = |name: &str| {
        request
            .headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case(name))
            .map(|h| String::from_utf8_lossy(h.value).into_owned())
    };
    if let Some(origin) = header("origin")
        && !rules.origins.iter().any(|o| o == &origin)
    {
        return Err(Refusal {
            status: "403 Forbidden",
            reason: format!("the origin {origin} may not connect"),
        });
    }
    if let Some(token) = &rules.token {
        let target = request.path.unwrap_or_default();
        let in_query = target
            .split_once('?')
            .map(|(_, query)| {
                query
                    .split('&')
                    .filter_map(|pair| pair.strip_prefix("token="))
                    .any(|given| constant_time_eq(given, token))
            })
            .unwrap_or(false);
        let in_header = header("authorization")
            .and_then(|v| v.strip_prefix("Bearer ").map(str::to_owned))
            .is_some_and(|given| constant_time_eq(given.trim(), token));
        if !(in_query || in_header) {
            return Err(Refusal {
                status: "401 Unauthorized",
                reason: "this server needs its access token (?token=...)".to_owned(),
            });
        }
    }
    Ok(())
}

/// Serves the gate on `listener` in front of `upstream` until the runtime
/// ends.
pub async fn serve(listener: TcpListener, upstream: SocketAddr, rules: Arc<GateRules>) {
    let open = Arc::new(AtomicUsize::new(0));
    loop {
        let mut client = match listener.accept().await {
            Ok((client, _)) => client,
            Err(_) => {
                // Out of descriptors, or a connection reset before it was
                // taken: the others go on.
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        if open.fetch_add(1, Ordering::SeqCst) >= rules.max_connections {
            open.fetch_sub(1, Ordering::SeqCst);
            tokio::spawn(async move {
                let _ = refuse(
                    &mut client,
                    &Refusal {
                        status: "503 Service Unavailable",
                        reason: "too many connections".to_owned(),
                    },
                )
                .await;
            });
            continue;
        }
        let (open, rules) = (open.clone(), rules.clone());
        tokio::spawn(async move {
            let _ = pass(client, upstream, &rules).await;
            open.fetch_sub(1, Ordering::SeqCst);
        });
    }
}

/// One connection: its head read and checked, then passed on.
async fn pass(
    mut client: TcpStream,
    upstream: SocketAddr,
    rules: &GateRules,
) -> std::io::Result<()> {
    let head = match tokio::time::timeout(rules.head_timeout, read_head(&mut client)).await {
        Ok(Ok(Some(head))) => head,
        Ok(Ok(None)) => {
            return refuse(
                &mut client,
                &Refusal {
                    status: "431 Request Header Fields Too Large",
                    reason: format!("a request's head has at most {HEAD_LIMIT} bytes"),
                },
            )
            .await;
        }
        // Closed, or too slow: nothing to answer.
        Ok(Err(_)) | Err(_) => return Ok(()),
    };
    if let Err(refusal) = admit(&head, rules) {
        return refuse(&mut client, &refusal).await;
    }
    let mut server = TcpStream::connect(upstream).await?;
    server.write_all(&head).await?;
    tokio::io::copy_bidirectional(&mut client, &mut server).await?;
    Ok(())
}

/// The bytes up to the end of the request's head (and any that came with
/// it); none if the head is longer than [`HEAD_LIMIT`].
async fn read_head(client: &mut TcpStream) -> std::io::Result<Option<Vec<u8>>> {
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 4096];
    loop {
        let n = client.read(&mut buf).await?;
        if n == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        head.extend_from_slice(&buf[..n]);
        if head.windows(4).any(|w| w == b"\r\n\r\n") {
            return Ok(Some(head));
        }
        if head.len() > HEAD_LIMIT {
            return Ok(None);
        }
    }
}

async fn refuse(client: &mut TcpStream, refusal: &Refusal) -> std::io::Result<()> {
    super::refuse::refuse(client, refusal.status, &refusal.reason).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(token: Option<&str>) -> GateRules {
        GateRules {
            token: token.map(str::to_owned),
            origins: vec!["https://app.foxglove.dev".to_owned()],
            max_connections: 4,
            head_timeout: Duration::from_secs(1),
        }
    }

    fn head(target: &str, extra: &str) -> Vec<u8> {
        format!(
            "GET {target} HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\n{extra}\r\n"
        )
        .into_bytes()
    }

    #[test]
    fn a_request_is_admitted_with_its_token_and_an_allowed_origin_only() {
        let open = rules(None);
        assert_eq!(admit(&head("/", ""), &open), Ok(()));
        assert_eq!(
            admit(&head("/", "Origin: https://app.foxglove.dev\r\n"), &open),
            Ok(())
        );
        let other =
            admit(&head("/", "Origin: https://evil.example\r\n"), &open).expect_err("refused");
        assert_eq!(other.status, "403 Forbidden");
        assert!(other.reason.contains("https://evil.example"));
        let guarded = rules(Some("abc123"));
        assert_eq!(admit(&head("/?token=abc123", ""), &guarded), Ok(()));
        assert_eq!(admit(&head("/?x=1&token=abc123", ""), &guarded), Ok(()));
        assert_eq!(
            admit(&head("/", "Authorization: Bearer abc123\r\n"), &guarded),
            Ok(())
        );
        for target in ["/", "/?token=abc12", "/?token=abc1234", "/?tokens=abc123"] {
            let refused = admit(&head(target, ""), &guarded).expect_err("refused");
            assert_eq!(refused.status, "401 Unauthorized", "{target}");
        }
        let garbage = admit(b"\x16\x03\x01 not http\r\n\r\n", &open).expect_err("refused");
        assert_eq!(garbage.status, "400 Bad Request");
    }
}
