//! The live study's web server: the participant's and the experimenter's
//! pages (served from the binary, no external assets), the engine's events
//! to them as server-sent events, their requests as JSON POSTs.
//!
//! Who may talk to it: every request's `Host` must name the server (a
//! page elsewhere cannot reach it through a rebound DNS name) and any
//! `Origin` must be the server's own (a page of another site in the same
//! browser cannot act on it). On a loopback address the participant's page
//! needs nothing more; on any other address it needs the access token,
//! and the experimenter's page always needs the experimenter's key. Bodies
//! are capped at 64 KiB, event streams at 64 and connections at 128 (one
//! more is answered 503 and closed); a connection that takes more than
//! 10 s to send a request's headers, or sits idle that long between
//! requests, is closed.

use std::collections::HashMap;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use crate::io::token::{constant_time_eq, random_token};
use axum::Router;
use axum::extract::{DefaultBodyLimit, Json, Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use serde_json::{Value, json};

use super::engine::{Action, Command, Control, Refusal, Reply, Shared};
use super::questionnaires::{ITEMS, PARTS, SCALE};

/// The largest request body.
pub const BODY_LIMIT: usize = 64 * 1024;
/// The largest chunk of camera and microphone a page may send: 600 ms of
/// 16-bit audio at 192 kHz, a 64 x 64 PNG and a 256 KiB camera frame, in
/// base64, with room to spare.
pub const SENSE_LIMIT: usize = 768 * 1024;
/// The most event streams open at once.
pub const MAX_STREAMS: usize = 64;
/// The most connections open at once: every event stream, and as many
/// again for pages and requests. One more is answered 503 and closed.
pub const MAX_CONNECTIONS: usize = 2 * MAX_STREAMS;
/// The longest a connection may take to send a request's headers, or wait
/// idle for its next request, before it is closed.
pub const HEADER_SECONDS: u64 = 10;

/// Who may use the server.
#[derive(Clone, Debug)]
pub struct Access {
    /// The participant's token (`None`: the participant's page needs none,
    /// on a loopback address only).
    pub token: Option<String>,
    /// The experimenter's key.
    pub key: String,
    /// The `Host` values that name the server (`None`: any, on an address
    /// of every interface, where the token guards instead).
    pub hosts: Option<Vec<String>>,
}

impl Access {
    /// The access for a server on `addr`: a token where the address is
    /// not loopback (`token`, or a fresh one), a fresh experimenter's key.
    pub fn for_addr(addr: SocketAddr, token: Option<String>) -> std::io::Result<Access> {
        let loopback = addr.ip().is_loopback();
        let token = match token {
            Some(t) => Some(t),
            None if loopback => None,
            None => Some(random_token()?),
        };
        let port = addr.port();
        let hosts = if addr.ip().is_unspecified() {
            None
        } else {
            let mut hosts = vec![format!("{addr}")];
            if loopback {
                hosts.extend([
                    format!("localhost:{port}"),
                    format!("127.0.0.1:{port}"),
                    format!("[::1]:{port}"),
                ]);
            }
            Some(hosts)
        };
        Ok(Access {
            token,
            key: random_token()?,
            hosts,
        })
    }
}

#[derive(Clone)]
struct App {
    commands: std::sync::mpsc::Sender<Command>,
    shared: Shared,
    access: Arc<Access>,
    streams: Arc<AtomicUsize>,
    /// Open event streams per participant page.
    pages: Arc<Mutex<HashMap<String, usize>>>,
}

/// A running server.
pub struct Server {
    runtime: Option<tokio::runtime::Runtime>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    addr: SocketAddr,
    access: Arc<Access>,
}

impl Server {
    /// Serves on `addr` (port 0: any free one), with the participant's
    /// `token` if given (see [`Access::for_addr`]), sending requests to
    /// `commands` and reading `shared`.
    pub fn start(
        addr: SocketAddr,
        token: Option<String>,
        commands: std::sync::mpsc::Sender<Command>,
        shared: Shared,
    ) -> std::io::Result<Server> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("affcore-study-http")
            .enable_io()
            .enable_time()
            .build()?;
        let listener = runtime.block_on(tokio::net::TcpListener::bind(addr))?;
        let addr = listener.local_addr()?;
        // The hosts a request may name are the bound address's (the port
        // given where 0 was asked for).
        let access = Arc::new(Access::for_addr(addr, token)?);
        let app = App {
            commands,
            shared,
            access: access.clone(),
            streams: Arc::new(AtomicUsize::new(0)),
            pages: Arc::new(Mutex::new(HashMap::new())),
        };
        let router = router(app);
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        runtime.spawn(accept(listener, router, stopped));
        Ok(Server {
            runtime: Some(runtime),
            stop: Some(stop),
            addr,
            access,
        })
    }

    /// Who may use it: the participant's token and the experimenter's key.
    pub fn access(&self) -> &Access {
        &self.access
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops it (open streams are ended by the board's `closed`).
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_timeout(std::time::Duration::from_secs(2));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Serves each connection the listener accepts until `stopped`, with at
/// most [`MAX_CONNECTIONS`] open and [`HEADER_SECONDS`] for each request's
/// headers. An accept that fails (out of file descriptors) is retried, so
/// no client can end the server.
async fn accept(
    listener: tokio::net::TcpListener,
    router: Router,
    stopped: tokio::sync::oneshot::Receiver<()>,
) {
    let permits = Arc::new(tokio::sync::Semaphore::new(MAX_CONNECTIONS));
    let mut stopped = std::pin::pin!(stopped);
    loop {
        let stream = tokio::select! {
            _ = &mut stopped => return,
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(e) => {
                    eprintln!("study server: cannot accept a connection: {e}");
                    tokio::time::sleep(std::time::Duration::from_millis(100)).await;
                    continue;
                }
            },
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            tokio::spawn(refuse_busy(stream));
            continue;
        };
        let service = hyper_util::service::TowerToHyperService::new(router.clone());
        tokio::spawn(async move {
            let _permit = permit;
            let mut http = hyper::server::conn::http1::Builder::new();
            http.timer(hyper_util::rt::TokioTimer::new())
                .header_read_timeout(std::time::Duration::from_secs(HEADER_SECONDS));
            // A client that breaks off or times out ends only its own connection.
            let _ = http
                .serve_connection(hyper_util::rt::TokioIo::new(stream), service)
                .await;
        });
    }
}

/// Answers a connection over [`MAX_CONNECTIONS`] with 503 and closes it,
/// giving up on a client that does not read within a second.
async fn refuse_busy(mut stream: tokio::net::TcpStream) {
    let refused = crate::io::refuse::refuse(
        &mut stream,
        "503 Service Unavailable",
        "the study server has as many connections open as it serves",
    );
    let _ = tokio::time::timeout(std::time::Duration::from_secs(1), refused).await;
}

fn router(app: App) -> Router {
    Router::new()
        .route("/", get(participant_page))
        .route("/experimenter", get(experimenter_page))
        .route("/assets/{name}", get(asset))
        .route("/api/join", post(join))
        .route("/api/act", post(act))
        .route(
            "/api/sense",
            post(sense).layer(DefaultBodyLimit::max(SENSE_LIMIT)),
        )
        .route("/api/events", get(events))
        .route("/api/questionnaire", get(questionnaire))
        .route("/api/view", get(view))
        .route("/api/view/events", get(view_events))
        .route("/api/control", post(control))
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .with_state(app)
}

/// Which credential a route needs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Need {
    Participant,
    Experimenter,
}

fn refuse(status: StatusCode, error: impl Into<String>) -> Response {
    (status, Json(json!({"error": error.into()}))).into_response()
}

/// Checks the request's host, origin and credential.
fn guard(
    app: &App,
    headers: &HeaderMap,
    query: &HashMap<String, String>,
    need: Need,
) -> Result<(), Response> {
    same_site(app, headers)?;
    let given = query.get("token").map(String::as_str).or_else(|| {
        headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
    });
    let want = match need {
        Need::Participant => app.access.token.as_deref(),
        Need::Experimenter => Some(app.access.key.as_str()),
    };
    match want {
        Some(want) if !given.is_some_and(|g| constant_time_eq(g, want)) => Err(refuse(
            StatusCode::UNAUTHORIZED,
            match need {
                Need::Participant => "this page needs the study's access token (?token=...)",
                Need::Experimenter => "this page needs the experimenter's key (?token=...)",
            },
        )),
        _ => Ok(()),
    }
}

/// Checks that the request names this server as its host and, if it
/// comes from a page, that the page is this server's.
fn same_site(app: &App, headers: &HeaderMap) -> Result<(), Response> {
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or_default();
    if let Some(hosts) = &app.access.hosts
        && !hosts.iter().any(|h| h.eq_ignore_ascii_case(host))
    {
        return Err(refuse(
            StatusCode::MISDIRECTED_REQUEST,
            format!("host {host:?} is not this server's"),
        ));
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or_default();
        if origin != format!("http://{host}") {
            return Err(refuse(
                StatusCode::FORBIDDEN,
                format!("origin {origin:?} is not this server's"),
            ));
        }
    }
    Ok(())
}

type Q = Query<HashMap<String, String>>;

fn page(body: &'static str) -> Response {
    let mut r = ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], body).into_response();
    secure_headers(r.headers_mut());
    r
}

/// No framing by other sites, no content sniffing, scripts and styles only
/// from the server itself.
fn secure_headers(h: &mut HeaderMap) {
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; media-src 'self' blob:; img-src 'self' data:; \
             frame-ancestors 'none'",
        ),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
}

async fn participant_page(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Participant) {
        return r;
    }
    page(include_str!("../../../../assets/study/participant.html"))
}

async fn experimenter_page(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Experimenter) {
        return r;
    }
    page(include_str!("../../../../assets/study/experimenter.html"))
}

/// The pages' scripts and style (no credential: they hold nothing).
async fn asset(
    State(app): State<App>,
    headers: HeaderMap,
    axum::extract::Path(name): axum::extract::Path<String>,
) -> Response {
    if let Err(r) = same_site(&app, &headers) {
        return r;
    }
    let (kind, body): (&str, &'static [u8]) = match name.as_str() {
        "study.css" => (
            "text/css",
            include_bytes!("../../../../assets/study/study.css"),
        ),
        "participant.js" => (
            "text/javascript",
            include_bytes!("../../../../assets/study/participant.js"),
        ),
        "experimenter.js" => (
            "text/javascript",
            include_bytes!("../../../../assets/study/experimenter.js"),
        ),
        "senses.js" => (
            "text/javascript",
            include_bytes!("../../../../assets/study/senses.js"),
        ),
        face if face.starts_with("face-") && face.ends_with(".png") => {
            return face_png(&face["face-".len()..face.len() - ".png".len()]);
        }
        other => match vendored(other) {
            Some(file) => file,
            None => return refuse(StatusCode::NOT_FOUND, format!("no asset {name:?}")),
        },
    };
    let mut r = ([(header::CONTENT_TYPE, kind)], body).into_response();
    secure_headers(r.headers_mut());
    r
}

/// face-api's script and its face detector's and expression net's
/// weights, as the npm package ships them.
fn vendored(name: &str) -> Option<(&'static str, &'static [u8])> {
    macro_rules! file {
        ($file:literal) => {
            include_bytes!(concat!("../../../../assets/study/vendor/face-api/", $file)).as_slice()
        };
    }
    Some(match name {
        "face-api.js" => ("text/javascript", file!("face-api.js")),
        "tiny_face_detector_model-weights_manifest.json" => (
            "application/json",
            file!("tiny_face_detector_model-weights_manifest.json"),
        ),
        "tiny_face_detector_model.bin" => (
            "application/octet-stream",
            file!("tiny_face_detector_model.bin"),
        ),
        "face_expression_model-weights_manifest.json" => (
            "application/json",
            file!("face_expression_model-weights_manifest.json"),
        ),
        "face_expression_model.bin" => (
            "application/octet-stream",
            file!("face_expression_model.bin"),
        ),
        _ => return None,
    })
}

/// NICO's LED face for a preset, as the recordings draw it.
fn face_png(preset: &str) -> Response {
    use affcore_components::nico::{FacePreset, face_image};
    use image::ImageEncoder as _;
    let Some(preset) = FacePreset::ALL.iter().copied().find(|p| p.name() == preset) else {
        return refuse(StatusCode::NOT_FOUND, format!("no face preset {preset:?}"));
    };
    let (w, h, pixels) = face_image(preset, 12);
    let mut png = Vec::new();
    let encoded = image::codecs::png::PngEncoder::new(&mut png).write_image(
        &pixels,
        w as u32,
        h as u32,
        image::ExtendedColorType::L8,
    );
    if let Err(e) = encoded {
        return refuse(StatusCode::INTERNAL_SERVER_ERROR, e.to_string());
    }
    let mut r = ([(header::CONTENT_TYPE, "image/png")], png).into_response();
    secure_headers(r.headers_mut());
    r
}

async fn ask(app: &App, make: impl FnOnce(Reply<()>) -> Command) -> Response {
    let (tx, rx) = tokio::sync::oneshot::channel();
    if app.commands.send(make(tx)).is_err() {
        return refuse(StatusCode::SERVICE_UNAVAILABLE, "the study has ended");
    }
    match rx.await {
        Ok(Ok(())) => Json(json!({"ok": true})).into_response(),
        Ok(Err(Refusal { status, error })) => refuse(
            StatusCode::from_u16(status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR),
            error,
        ),
        Err(_) => refuse(StatusCode::SERVICE_UNAVAILABLE, "the study has ended"),
    }
}

/// A page id: 1 to 64 letters, digits, `-` or `_`.
fn page_id(id: &str) -> Result<String, Response> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(id.to_owned())
    } else {
        Err(refuse(
            StatusCode::BAD_REQUEST,
            "field `page`: 1 to 64 letters, digits, '-' or '_'",
        ))
    }
}

/// A participant page's request body: checked as the route needs it, its
/// JSON parsed, its page id checked.
fn participant_body<T>(
    app: &App,
    headers: &HeaderMap,
    q: &HashMap<String, String>,
    body: Result<Json<T>, axum::extract::rejection::JsonRejection>,
    page: impl Fn(&T) -> &str,
) -> Result<(T, String), Response> {
    guard(app, headers, q, Need::Participant)?;
    let body = body.map_err(|e| refuse(e.status(), e.body_text()))?.0;
    let id = page_id(page(&body))?;
    Ok((body, id))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JoinBody {
    page: String,
}

async fn join(
    State(app): State<App>,
    headers: HeaderMap,
    Query(q): Q,
    body: Result<Json<JoinBody>, axum::extract::rejection::JsonRejection>,
) -> Response {
    match participant_body(&app, &headers, &q, body, |b| &b.page) {
        Ok((_, page)) => ask(&app, |reply| Command::Join { page, reply }).await,
        Err(r) => r,
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActBody {
    page: String,
    action: Value,
}

async fn act(
    State(app): State<App>,
    headers: HeaderMap,
    Query(q): Q,
    body: Result<Json<ActBody>, axum::extract::rejection::JsonRejection>,
) -> Response {
    let (body, page) = match participant_body(&app, &headers, &q, body, |b| &b.page) {
        Ok(b) => b,
        Err(r) => return r,
    };
    let action: Action = match serde_json::from_value(body.action) {
        Ok(a) => a,
        Err(e) => return refuse(StatusCode::BAD_REQUEST, format!("field `action`: {e}")),
    };
    ask(&app, |reply| Command::Act {
        page,
        action,
        reply,
    })
    .await
}

/// A chunk of the participant's camera and microphone.
async fn sense(
    State(app): State<App>,
    headers: HeaderMap,
    Query(q): Q,
    body: Result<Json<super::perception::PageChunk>, axum::extract::rejection::JsonRejection>,
) -> Response {
    match participant_body(&app, &headers, &q, body, |b| &b.page) {
        Ok((chunk, _)) => {
            ask(&app, |reply| Command::Sense {
                chunk: Box::new(chunk),
                reply,
            })
            .await
        }
        Err(r) => r,
    }
}

async fn control(
    State(app): State<App>,
    headers: HeaderMap,
    Query(q): Q,
    body: Result<Json<Value>, axum::extract::rejection::JsonRejection>,
) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Experimenter) {
        return r;
    }
    let control: Control = match body.map(|Json(v)| serde_json::from_value(v)) {
        Ok(Ok(c)) => c,
        Ok(Err(e)) => return refuse(StatusCode::BAD_REQUEST, format!("field `action`: {e}")),
        Err(e) => return refuse(e.status(), e.body_text()),
    };
    ask(&app, |reply| Command::Control { control, reply }).await
}

async fn questionnaire(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Participant) {
        return r;
    }
    let parts: Vec<Value> = PARTS
        .iter()
        .map(|(key, title, instruction)| {
            json!({
                "key": key,
                "title": title,
                "instruction": instruction,
                "items": ITEMS.iter().filter(|i| i.questionnaire == *key).collect::<Vec<_>>(),
            })
        })
        .collect();
    Json(json!({"scale": SCALE, "parts": parts})).into_response()
}

async fn view(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Experimenter) {
        return r;
    }
    let view = app
        .shared
        .board
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .view
        .clone();
    Json(view).into_response()
}

/// Counts an open event stream; the last of a page's to close tells the
/// engine the page is gone.
struct StreamGuard {
    app: App,
    page: Option<String>,
}

impl StreamGuard {
    fn open(app: &App, page: Option<String>) -> Result<StreamGuard, Response> {
        if app.streams.fetch_add(1, Ordering::SeqCst) >= MAX_STREAMS {
            app.streams.fetch_sub(1, Ordering::SeqCst);
            return Err(refuse(
                StatusCode::SERVICE_UNAVAILABLE,
                format!("{MAX_STREAMS} event streams are open already"),
            ));
        }
        if let Some(p) = &page {
            *app.pages
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .entry(p.clone())
                .or_default() += 1;
            let _ = app.commands.send(Command::Back { page: p.clone() });
        }
        Ok(StreamGuard {
            app: app.clone(),
            page,
        })
    }
}

impl Drop for StreamGuard {
    fn drop(&mut self) {
        self.app.streams.fetch_sub(1, Ordering::SeqCst);
        if let Some(p) = &self.page {
            let mut pages = self
                .app
                .pages
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            let left = pages.get_mut(p).map(|n| {
                *n = n.saturating_sub(1);
                *n
            });
            if left == Some(0) {
                pages.remove(p);
                let _ = self.app.commands.send(Command::Left { page: p.clone() });
            }
        }
    }
}

struct PageStream {
    guard: StreamGuard,
    page: String,
    next: u64,
    version: tokio::sync::watch::Receiver<u64>,
}

/// The participant's events from `after` (or the stream's `Last-Event-ID`),
/// for the page that holds the session; the stream ends when another
/// participant's session begins or the study ends.
async fn events(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Participant) {
        return r;
    }
    let page = match page_id(q.get("page").map_or("", String::as_str)) {
        Ok(p) => p,
        Err(r) => return r,
    };
    let holder = app
        .shared
        .board
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .page
        .clone();
    if holder.as_deref() != Some(page.as_str()) {
        return refuse(
            StatusCode::CONFLICT,
            "this page does not hold the running session (join first)",
        );
    }
    let next = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .or(q.get("after").map(String::as_str))
        .and_then(|v| v.parse::<u64>().ok())
        .map_or(0, |n| n + 1);
    let guard = match StreamGuard::open(&app, Some(page.clone())) {
        Ok(g) => g,
        Err(r) => return r,
    };
    let version = app.shared.version.subscribe();
    let state = PageStream {
        guard,
        page,
        next,
        version,
    };
    let stream = futures_util::stream::unfold(state, |mut st| async move {
        loop {
            let (item, ended) = {
                let b = st
                    .guard
                    .app
                    .shared
                    .board
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner);
                let held = b.page.as_deref() == Some(st.page.as_str());
                if !held && b.events.is_empty() {
                    return None;
                }
                let from = st.next.max(b.first);
                let item = b
                    .events
                    .get((from - b.first) as usize)
                    .map(|e| (from, e.to_string()));
                // Another participant's session, or the study's end: the
                // stream ends once it has sent what is there.
                (item, b.closed || !held)
            };
            if let Some((seq, data)) = item {
                st.next = seq + 1;
                let event = Event::default().id(seq.to_string()).data(data);
                return Some((Ok::<_, Infallible>(event), st));
            }
            if ended {
                return None;
            }
            if st.version.changed().await.is_err() {
                return None;
            }
        }
    });
    let mut r = Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response();
    secure_headers(r.headers_mut());
    r
}

struct ViewStream {
    _guard: StreamGuard,
    last: String,
    version: tokio::sync::watch::Receiver<u64>,
    app: App,
}

/// The experimenter's view, each time it changes.
async fn view_events(State(app): State<App>, headers: HeaderMap, Query(q): Q) -> Response {
    if let Err(r) = guard(&app, &headers, &q, Need::Experimenter) {
        return r;
    }
    let guard = match StreamGuard::open(&app, None) {
        Ok(g) => g,
        Err(r) => return r,
    };
    let state = ViewStream {
        _guard: guard,
        last: String::new(),
        version: app.shared.version.subscribe(),
        app: app.clone(),
    };
    let stream = futures_util::stream::unfold(state, |mut st| async move {
        loop {
            let (view, closed) = {
                let b = st
                    .app
                    .shared
                    .board
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner);
                (b.view.to_string(), b.closed)
            };
            if view != st.last {
                st.last = view.clone();
                return Some((Ok::<_, Infallible>(Event::default().data(view)), st));
            }
            if closed || st.version.changed().await.is_err() {
                return None;
            }
        }
    });
    let mut r = Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response();
    secure_headers(r.headers_mut());
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn app(access: Access) -> App {
        App {
            commands: std::sync::mpsc::channel().0,
            shared: Shared::new(),
            access: Arc::new(access),
            streams: Arc::new(AtomicUsize::new(0)),
            pages: Arc::new(Mutex::new(HashMap::new())),
        }
    }

    fn headers(pairs: &[(header::HeaderName, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(k.clone(), HeaderValue::from_str(v).expect("header"));
        }
        h
    }

    #[test]
    fn loopback_needs_no_token_but_checks_host_and_origin() {
        let addr: SocketAddr = "127.0.0.1:8080".parse().expect("addr");
        let access = Access::for_addr(addr, None).expect("access");
        assert!(access.token.is_none());
        assert_eq!(access.key.len(), 32);
        let key = access.key.clone();
        let app = app(access);
        let none = HashMap::new();
        let ok = headers(&[(header::HOST, "localhost:8080")]);
        assert!(guard(&app, &ok, &none, Need::Participant).is_ok());
        // A rebound DNS name reaching the loopback port.
        let rebound = headers(&[(header::HOST, "evil.example:8080")]);
        let r = guard(&app, &rebound, &none, Need::Participant).expect_err("host");
        assert_eq!(r.status(), StatusCode::MISDIRECTED_REQUEST);
        // Another site's page in the same browser.
        let cross = headers(&[
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://evil.example"),
        ]);
        let r = guard(&app, &cross, &none, Need::Participant).expect_err("origin");
        assert_eq!(r.status(), StatusCode::FORBIDDEN);
        let same = headers(&[
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://127.0.0.1:8080"),
        ]);
        assert!(guard(&app, &same, &none, Need::Participant).is_ok());
        // The experimenter's page needs the key, in the query or as a bearer.
        let r = guard(&app, &ok, &none, Need::Experimenter).expect_err("key");
        assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
        let q = HashMap::from([("token".to_owned(), key.clone())]);
        assert!(guard(&app, &ok, &q, Need::Experimenter).is_ok());
        let bearer = headers(&[
            (header::HOST, "localhost:8080"),
            (header::AUTHORIZATION, &format!("Bearer {key}")),
        ]);
        assert!(guard(&app, &bearer, &none, Need::Experimenter).is_ok());
        let wrong = HashMap::from([("token".to_owned(), "0".repeat(32))]);
        assert!(guard(&app, &ok, &wrong, Need::Experimenter).is_err());
    }

    #[test]
    fn another_address_needs_the_token() {
        let addr: SocketAddr = "0.0.0.0:8080".parse().expect("addr");
        let access = Access::for_addr(addr, None).expect("access");
        let token = access.token.clone().expect("a token is made");
        assert!(access.hosts.is_none());
        let app = app(access);
        let h = headers(&[(header::HOST, "192.0.2.7:8080")]);
        let r = guard(&app, &h, &HashMap::new(), Need::Participant).expect_err("token");
        assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
        let q = HashMap::from([("token".to_owned(), token)]);
        assert!(guard(&app, &h, &q, Need::Participant).is_ok());
        let given = Access::for_addr(addr, Some("t0ken".into())).expect("access");
        assert_eq!(given.token.as_deref(), Some("t0ken"));
    }

    #[test]
    fn page_ids_are_short_and_plain() {
        assert!(page_id("a-Z_09").is_ok());
        for bad in ["", "a b", "x\u{e9}", &"x".repeat(65), "../x"] {
            assert!(page_id(bad).is_err(), "{bad:?}");
        }
        assert_ne!(
            random_token().expect("token"),
            random_token().expect("token")
        );
    }
}
