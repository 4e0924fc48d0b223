//! A plain-text HTTP answer written straight to a connection, then closed:
//! for servers that refuse a connection before any HTTP library reads it
//! (the live view's gate, the live study's server over its connection cap).

use tokio::io::AsyncWriteExt as _;
use tokio::net::TcpStream;

/// Answers `client` with `status` (`503 Service Unavailable`) and `reason`
/// as the body, and closes it; a 503 also says to retry in a second.
pub async fn refuse(client: &mut TcpStream, status: &str, reason: &str) -> std::io::Result<()> {
    let body = format!("{reason}\n");
    let retry = if status.starts_with("503") {
        "Retry-After: 1\r\n"
    } else {
        ""
    };
    let response = format!(
        "HTTP/1.1 {status}\r\n{retry}Content-Type: text/plain; charset=utf-8\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    client.write_all(response.as_bytes()).await?;
    client.shutdown().await
}
