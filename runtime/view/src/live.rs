//! `policyc run --serve ADDR`: the page and the run's events as they happen.
//!
//! The run publishes every trace line to a [`Hub`]; a [`LiveServer`] (tiny_http, one thread per
//! request) answers `GET /` with the live page, `GET /events` with a server-sent-event stream
//! (`id: N` / `data: <trace line>` per event, from the first — or after `Last-Event-ID`, so a
//! reconnecting page misses nothing — then `event: done` once the run is over), and
//! `GET /trace.jsonl` with the trace so far. A client that goes away only ends its own thread:
//! the run never waits for a client, and a slow one is left behind, not waited for.

use std::io::{self, Write};
use std::net::SocketAddr;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Event-stream clients served at once; more get `503`.
const MAX_CLIENTS: usize = 32;
/// A comment line on an idle stream this often, so a dead connection is noticed.
const KEEP_ALIVE: Duration = Duration::from_secs(10);

/// How a run's stream ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Finish {
    /// The run ended (its `end` event is the last line).
    Ended,
    /// The run was stopped before its end (Ctrl-C).
    Stopped,
}

impl Finish {
    fn name(self) -> &'static str {
        match self {
            Finish::Ended => "ended",
            Finish::Stopped => "stopped",
        }
    }
}

#[derive(Default)]
struct HubState {
    lines: Vec<Arc<str>>,
    finish: Option<Finish>,
    clients: usize,
}

/// The trace lines of a live run, shared by the run (which publishes) and the stream clients.
#[derive(Default)]
pub struct Hub {
    state: Mutex<HubState>,
    changed: Condvar,
}

impl Hub {
    pub fn new() -> Arc<Hub> {
        Arc::new(Hub::default())
    }

    fn lock(&self) -> MutexGuard<'_, HubState> {
        // A client thread that panicked leaves the lines intact: keep going.
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Append one trace line (without its newline) and wake the clients.
    pub fn publish(&self, line: &str) {
        self.lock().lines.push(Arc::from(line));
        self.changed.notify_all();
    }

    /// No more lines: clients send what they have not sent yet, then `event: done`.
    pub fn finish(&self, how: Finish) {
        self.lock().finish.get_or_insert(how);
        self.changed.notify_all();
    }

    /// Lines published so far.
    pub fn len(&self) -> usize {
        self.lock().lines.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every line so far, each with its newline: the trace up to now.
    pub fn snapshot(&self) -> String {
        let state = self.lock();
        let mut text = String::with_capacity(state.lines.iter().map(|l| l.len() + 1).sum());
        for line in &state.lines {
            text.push_str(line);
            text.push('\n');
        }
        text
    }

    /// Lines from `from` on; waits up to `timeout` when there are none and the run goes on.
    fn wait_from(&self, from: usize, timeout: Duration) -> (Vec<Arc<str>>, Option<Finish>) {
        let mut state = self.lock();
        if state.lines.len() <= from && state.finish.is_none() {
            state = self
                .changed
                .wait_timeout(state, timeout)
                .map(|(s, _)| s)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        let lines = state.lines.get(from..).map(<[_]>::to_vec).unwrap_or_default();
        (lines, state.finish)
    }

    fn enter(&self) -> bool {
        let mut state = self.lock();
        if state.clients >= MAX_CLIENTS {
            return false;
        }
        state.clients += 1;
        true
    }

    fn leave(&self) {
        self.lock().clients -= 1;
        self.changed.notify_all();
    }

    /// Wait until no client is streaming, at most `linger`.
    fn drain(&self, linger: Duration) {
        let deadline = Instant::now() + linger;
        let mut state = self.lock();
        while state.clients > 0 {
            let Some(left) = deadline.checked_duration_since(Instant::now()) else { return };
            state =
                self.changed.wait_timeout(state, left).map(|(s, _)| s).unwrap_or_else(|p| p.into_inner().0);
        }
    }
}

/// The HTTP server of a live run.
pub struct LiveServer {
    server: Arc<tiny_http::Server>,
    hub: Arc<Hub>,
    accept: Option<JoinHandle<()>>,
    addr: SocketAddr,
}

impl LiveServer {
    /// Listen on `addr` (`127.0.0.1:0` picks a free port) and serve `page` and `hub`'s stream.
    pub fn start(addr: &str, page: String, hub: Arc<Hub>) -> io::Result<LiveServer> {
        let server = tiny_http::Server::http(addr).map_err(|e| {
            io::Error::new(io::ErrorKind::AddrNotAvailable, format!("cannot listen on {addr}: {e}"))
        })?;
        let addr = server.server_addr().to_ip().ok_or_else(|| io::Error::other("not an IP address"))?;
        let server = Arc::new(server);
        let page: Arc<str> = Arc::from(page);
        let accept = {
            let (server, hub) = (Arc::clone(&server), Arc::clone(&hub));
            std::thread::Builder::new().name("policyc-serve".into()).spawn(move || {
                for request in server.incoming_requests() {
                    let (hub, page) = (Arc::clone(&hub), Arc::clone(&page));
                    // One thread per request: a stream lives as long as its client.
                    let spawned = std::thread::Builder::new()
                        .name("policyc-client".into())
                        .spawn(move || answer(request, &hub, &page));
                    if spawned.is_err() {
                        // No thread to answer with: the client sees its connection close.
                        continue;
                    }
                }
            })?
        };
        Ok(LiveServer { server, hub, accept: Some(accept), addr })
    }

    /// The address it listens on (with the port picked for `:0`).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// After [`Hub::finish`]: give the streaming clients up to `linger` to receive the rest,
    /// then stop listening.
    pub fn shutdown(mut self, linger: Duration) {
        self.hub.drain(linger);
        self.stop();
    }

    fn stop(&mut self) {
        self.server.unblock();
        if let Some(accept) = self.accept.take() {
            let _ = accept.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

fn header(name: &str, value: &str) -> tiny_http::Header {
    // Both are ASCII constants of this module.
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()).unwrap_or_else(|()| {
        tiny_http::Header::from_bytes(&b"X-Invalid"[..], &b"1"[..]).expect("ASCII header")
    })
}

fn answer(request: tiny_http::Request, hub: &Hub, page: &str) {
    let path = request.url().split('?').next().unwrap_or("/").to_string();
    if *request.method() != tiny_http::Method::Get {
        let _ = request.respond(tiny_http::Response::from_string("only GET\n").with_status_code(405));
        return;
    }
    let respond = |request: tiny_http::Request, body: String, kind: &str| {
        let response = tiny_http::Response::from_string(body)
            .with_header(header("Content-Type", kind))
            .with_header(header("Cache-Control", "no-store"));
        let _ = request.respond(response);
    };
    match path.as_str() {
        "/" | "/index.html" => respond(request, page.to_string(), "text/html; charset=utf-8"),
        "/trace.jsonl" => respond(request, hub.snapshot(), "application/x-ndjson; charset=utf-8"),
        "/events" => {
            if !hub.enter() {
                let _ = request
                    .respond(tiny_http::Response::from_string("too many clients\n").with_status_code(503));
                return;
            }
            let resume = request
                .headers()
                .iter()
                .find(|h| h.field.equiv("Last-Event-ID"))
                .and_then(|h| h.value.as_str().trim().parse::<usize>().ok())
                .map_or(0, |id| id + 1);
            let writer = request.into_writer();
            // Whatever happens to the client, the run goes on.
            let _ = stream(writer, hub, resume);
            hub.leave();
        }
        _ => respond(request, "not found\n".to_string(), "text/plain; charset=utf-8"),
    }
}

/// Write the event stream from line `from` until the run is over or the client goes away.
fn stream(mut out: Box<dyn Write + Send>, hub: &Hub, mut from: usize) -> io::Result<()> {
    out.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream; charset=utf-8\r\nCache-Control: no-store\r\n\
          Connection: close\r\n\r\nretry: 1000\n\n",
    )?;
    out.flush()?;
    loop {
        let (lines, finish) = hub.wait_from(from, KEEP_ALIVE);
        if lines.is_empty() && finish.is_none() {
            out.write_all(b": keep-alive\n\n")?;
            out.flush()?;
            continue;
        }
        let mut chunk = String::new();
        for line in &lines {
            chunk.push_str("id: ");
            chunk.push_str(&from.to_string());
            chunk.push_str("\ndata: ");
            chunk.push_str(line);
            chunk.push_str("\n\n");
            from += 1;
        }
        if let (Some(how), true) = (finish, lines.is_empty()) {
            chunk.push_str(&format!("event: done\ndata: {{\"how\":\"{}\"}}\n\n", how.name()));
            out.write_all(chunk.as_bytes())?;
            out.flush()?;
            return Ok(());
        }
        out.write_all(chunk.as_bytes())?;
        out.flush()?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{BufRead, BufReader, Read};
    use std::net::TcpStream;

    fn get(addr: SocketAddr, path: &str, extra: &str) -> TcpStream {
        let mut stream = TcpStream::connect(addr).expect("connects");
        stream.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
        write!(stream, "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n{extra}\r\n")
            .expect("request");
        stream
    }

    #[test]
    fn the_stream_replays_then_follows_then_says_done() {
        let hub = Hub::new();
        hub.publish("{\"event\":\"begin\"}");
        let server =
            LiveServer::start("127.0.0.1:0", "<p>page</p>".into(), Arc::clone(&hub)).expect("listens");
        let mut page = String::new();
        get(server.addr(), "/", "").read_to_string(&mut page).expect("page");
        assert!(page.starts_with("HTTP/1.1 200") && page.ends_with("<p>page</p>"), "{page}");

        let mut reader = BufReader::new(get(server.addr(), "/events", ""));
        let mut data = Vec::new();
        let mut line = String::new();
        let mut published = false;
        loop {
            line.clear();
            if reader.read_line(&mut line).expect("reads") == 0 {
                break;
            }
            if let Some(rest) = line.strip_prefix("data: ") {
                data.push(rest.trim().to_string());
                if !published {
                    published = true;
                    hub.publish("{\"event\":\"tick\",\"tick\":0}");
                    hub.finish(Finish::Ended);
                }
            }
        }
        assert_eq!(data, ["{\"event\":\"begin\"}", "{\"event\":\"tick\",\"tick\":0}", "{\"how\":\"ended\"}"]);

        // A reconnecting client resumes after the last id it saw.
        let mut rest = String::new();
        BufReader::new(get(server.addr(), "/events", "Last-Event-ID: 0\r\n"))
            .read_to_string(&mut rest)
            .expect("reads");
        assert!(rest.contains("id: 1\ndata: {\"event\":\"tick\"") && !rest.contains("id: 0\n"), "{rest}");
        server.shutdown(Duration::from_secs(2));
    }

    #[test]
    fn a_client_that_leaves_does_not_block_publishing() {
        let hub = Hub::new();
        let server = LiveServer::start("127.0.0.1:0", String::new(), Arc::clone(&hub)).expect("listens");
        drop(get(server.addr(), "/events", ""));
        for tick in 0..2000 {
            hub.publish(&format!("{{\"event\":\"tick\",\"tick\":{tick}}}"));
        }
        assert_eq!(hub.len(), 2000);
        hub.finish(Finish::Stopped);
        server.shutdown(Duration::from_secs(5));
        assert_eq!(hub.lock().clients, 0, "the stream thread noticed its client left");
    }

    #[test]
    fn an_address_in_use_is_an_error() {
        let first = LiveServer::start("127.0.0.1:0", String::new(), Hub::new()).expect("listens");
        let error =
            LiveServer::start(&first.addr().to_string(), String::new(), Hub::new()).err().expect("in use");
        assert!(error.to_string().contains("cannot listen on"), "{error}");
    }
}
