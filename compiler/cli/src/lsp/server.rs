//! The server's event loop: documents, the background analysis, and request dispatch.
//!
//! Responsiveness while typing comes from two rules:
//! - one analysis thread takes the *newest* text of each document from a queue keyed by URI,
//!   so a `didChange` replaces a queued older version before it is ever checked;
//! - a finished analysis whose version is no longer the document's current one is dropped
//!   unpublished, so a stale check never overwrites newer diagnostics.
//!
//! Requests that need the analysis of the current version (hover, definition, …) wait in
//! `pending` until it arrives instead of blocking the loop; `formatting` needs only the text
//! and is answered at once. Every handler runs under `catch_unwind`: a bug becomes an
//! `InternalError` response and a line on stderr, never a dead server.

use super::handlers;
use super::snapshot::Snapshot;
use super::stdlib::StdlibDocument;
use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::Uri;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{mpsc, Arc, Condvar, Mutex};

/// What the event loop reacts to: a client message or a finished analysis.
pub enum Event {
    Client(Message),
    Analyzed(Analyzed),
    /// The client's input stream ended (or it broke the protocol).
    ClientGone,
}

pub struct Analyzed {
    uri: Uri,
    version: i32,
    /// The snapshot, or the panic message if the compiler panicked on this text.
    outcome: Result<Arc<Snapshot>, String>,
}

/// One document version waiting to be analysed.
struct Job {
    uri: Uri,
    version: i32,
    text: Arc<str>,
    read_only: bool,
}

/// The newest unanalysed version of every document, shared with the analysis thread.
#[derive(Default)]
struct Queue {
    jobs: BTreeMap<String, Job>,
    stopped: bool,
}

#[derive(Clone, Default)]
struct Scheduler {
    queue: Arc<(Mutex<Queue>, Condvar)>,
}

impl Scheduler {
    /// Queue `job`, replacing any older queued version of the same document.
    fn submit(&self, job: Job) {
        let (lock, ready) = &*self.queue;
        if let Ok(mut queue) = lock.lock() {
            queue.jobs.insert(job.uri.as_str().to_string(), job);
            ready.notify_one();
        }
    }

    fn forget(&self, uri: &Uri) {
        if let Ok(mut queue) = self.queue.0.lock() {
            queue.jobs.remove(uri.as_str());
        }
    }

    fn stop(&self) {
        let (lock, ready) = &*self.queue;
        if let Ok(mut queue) = lock.lock() {
            queue.stopped = true;
            ready.notify_all();
        }
    }

    /// Block until a job is queued; `None` once stopped.
    fn next_job(&self) -> Option<Job> {
        let (lock, ready) = &*self.queue;
        let mut queue = lock.lock().ok()?;
        loop {
            if queue.stopped {
                return None;
            }
            if let Some((_, job)) = queue.jobs.pop_first() {
                return Some(job);
            }
            queue = ready.wait(queue).ok()?;
        }
    }

    /// The analysis thread: analyse jobs until stopped, sending each result to the loop.
    fn spawn_worker(
        &self,
        events: mpsc::Sender<Event>,
        stdlib: Option<StdlibDocument>,
    ) -> std::io::Result<()> {
        let scheduler = self.clone();
        std::thread::Builder::new().name("policyc-analysis".to_string()).spawn(move || {
            while let Some(job) = scheduler.next_job() {
                let Job { uri, version, text, read_only } = job;
                let stdlib = stdlib.clone();
                let job_uri = uri.clone();
                let outcome = catch_unwind(AssertUnwindSafe(|| {
                    Arc::new(Snapshot::analyze(job_uri, version, &text, stdlib, read_only))
                }))
                .map_err(|payload| panic_message(payload.as_ref()));
                if let Err(message) = &outcome {
                    eprintln!(
                        "policyc lsp: the analysis of {} (version {version}) panicked: {message}",
                        uri.as_str()
                    );
                }
                if events.send(Event::Analyzed(Analyzed { uri, version, outcome })).is_err() {
                    return;
                }
            }
        })?;
        Ok(())
    }
}

/// An open document: its current text and the newest analysis of any version.
struct Document {
    version: i32,
    text: Arc<str>,
    snapshot: Option<Arc<Snapshot>>,
    /// The panic message if analysing the current version panicked.
    failed: Option<String>,
    read_only: bool,
}

impl Document {
    fn fresh_snapshot(&self) -> Option<&Arc<Snapshot>> {
        self.snapshot.as_ref().filter(|s| s.version == self.version)
    }
}

/// A request waiting for the current version of its document to be analysed.
struct Pending {
    request: Request,
    uri: Uri,
}

pub struct Server {
    /// Only its sender is used here; the caller forwards its receiver into the event channel.
    connection: lsp_server::Connection,
    scheduler: Scheduler,
    documents: BTreeMap<String, Document>,
    pending: Vec<Pending>,
    stdlib: Option<StdlibDocument>,
    shutdown_requested: bool,
}

/// How the loop ended.
pub enum Exit {
    /// `exit` after `shutdown`: exit code 0.
    Clean,
    /// `exit` without `shutdown`, or the client vanished: exit code 1 (as the protocol says).
    Abrupt,
}

impl Server {
    pub fn new(connection: lsp_server::Connection, stdlib: Option<StdlibDocument>) -> Server {
        Server {
            connection,
            scheduler: Scheduler::default(),
            documents: BTreeMap::new(),
            pending: Vec::new(),
            stdlib,
            shutdown_requested: false,
        }
    }

    /// Run until `exit`. `events` receives client messages (forwarded by the caller) and
    /// analyses; `analysis_events` is the sender the analysis thread reports on.
    pub fn run(mut self, events: mpsc::Receiver<Event>, analysis_events: mpsc::Sender<Event>) -> Exit {
        if let Err(err) = self.scheduler.spawn_worker(analysis_events, self.stdlib.clone()) {
            eprintln!("policyc lsp: cannot start the analysis thread: {err}");
            return Exit::Abrupt;
        }
        let exit = loop {
            let Ok(event) = events.recv() else { break Exit::Abrupt };
            match event {
                Event::Client(Message::Request(request)) => self.on_request(request),
                Event::Client(Message::Notification(notification)) => {
                    if notification.method == "exit" {
                        break if self.shutdown_requested { Exit::Clean } else { Exit::Abrupt };
                    }
                    self.on_notification(notification);
                }
                // The server sends no requests, so any response is unsolicited: ignore it.
                Event::Client(Message::Response(_)) => {}
                Event::Analyzed(analyzed) => self.on_analyzed(analyzed),
                Event::ClientGone => break Exit::Abrupt,
            }
        };
        self.scheduler.stop();
        exit
    }

    fn send(&self, message: impl Into<Message>) {
        // A closed output means the client is gone; the loop ends when its input closes too.
        let _ = self.connection.sender.send(message.into());
    }

    fn respond_error(&self, id: RequestId, code: ErrorCode, message: impl Into<String>) {
        self.send(Response::new_err(id, code as i32, message.into()));
    }

    fn on_request(&mut self, request: Request) {
        if self.shutdown_requested {
            self.respond_error(request.id, ErrorCode::InvalidRequest, "the server is shutting down");
            return;
        }
        match request.method.as_str() {
            "shutdown" => {
                self.shutdown_requested = true;
                self.send(Response::new_ok(request.id, serde_json::Value::Null));
            }
            "initialize" => {
                self.respond_error(
                    request.id,
                    ErrorCode::InvalidRequest,
                    "the server is already initialized",
                );
            }
            "textDocument/formatting" => self.answer_formatting(request),
            method if handlers::needs_snapshot(method) => {
                let Some(uri) = handlers::request_uri(&request) else {
                    self.respond_error(
                        request.id,
                        ErrorCode::InvalidParams,
                        "no textDocument.uri in the request",
                    );
                    return;
                };
                match self.documents.get(uri.as_str()) {
                    None => self.send(Response::new_ok(request.id, serde_json::Value::Null)),
                    Some(document) => {
                        if let Some(snapshot) = document.fresh_snapshot() {
                            let snapshot = Arc::clone(snapshot);
                            self.answer(request, &snapshot);
                        } else if let Some(message) = &document.failed {
                            let message = format!("the analysis of this document failed: {message}");
                            self.respond_error(request.id, ErrorCode::InternalError, message);
                        } else {
                            self.pending.push(Pending { request, uri });
                        }
                    }
                }
            }
            _ => {
                let message = format!("unknown request `{}`", request.method);
                self.respond_error(request.id, ErrorCode::MethodNotFound, message);
            }
        }
    }

    /// Answer a request from a snapshot.
    fn answer(&self, request: Request, snapshot: &Snapshot) {
        let id = request.id.clone();
        let method = request.method.clone();
        self.answer_with(id, &method, || handlers::handle(request, snapshot));
    }

    /// Send what `handler` computes; a panic in it becomes an `InternalError` response and a
    /// line on stderr, so the client never sees the server die.
    fn answer_with(
        &self,
        id: RequestId,
        method: &str,
        handler: impl FnOnce() -> Result<serde_json::Value, handlers::HandlerError>,
    ) {
        match catch_unwind(AssertUnwindSafe(handler)) {
            Ok(Ok(result)) => self.send(Response::new_ok(id, result)),
            Ok(Err(handlers::HandlerError::InvalidParams(message))) => {
                self.respond_error(id, ErrorCode::InvalidParams, message)
            }
            Err(payload) => {
                let message = panic_message(payload.as_ref());
                eprintln!("policyc lsp: the `{method}` handler panicked: {message}");
                self.respond_error(
                    id,
                    ErrorCode::InternalError,
                    format!("internal error in `{method}`: {message}"),
                );
            }
        }
    }

    fn answer_formatting(&self, request: Request) {
        let id = request.id.clone();
        let Some(uri) = handlers::request_uri(&request) else {
            self.respond_error(id, ErrorCode::InvalidParams, "no textDocument.uri in the request");
            return;
        };
        let Some(document) = self.documents.get(uri.as_str()) else {
            self.send(Response::new_ok(id, serde_json::Value::Null));
            return;
        };
        if document.read_only {
            self.send(Response::new_ok(id, serde_json::Value::Null));
            return;
        }
        let text = Arc::clone(&document.text);
        self.answer_with(id, "textDocument/formatting", || Ok(handlers::formatting(&text)));
    }

    fn on_notification(&mut self, notification: Notification) {
        let method = notification.method.clone();
        let handled = catch_unwind(AssertUnwindSafe(|| self.dispatch_notification(notification)));
        if let Err(payload) = handled {
            eprintln!("policyc lsp: handling `{method}` panicked: {}", panic_message(payload.as_ref()));
        }
    }

    fn dispatch_notification(&mut self, notification: Notification) {
        use lsp_types::{
            CancelParams, DidChangeTextDocumentParams, DidCloseTextDocumentParams, DidOpenTextDocumentParams,
            DidSaveTextDocumentParams,
        };
        match notification.method.as_str() {
            "textDocument/didOpen" => {
                if let Ok(params) = serde_json::from_value::<DidOpenTextDocumentParams>(notification.params) {
                    let item = params.text_document;
                    self.set_text(item.uri, item.version, Arc::from(item.text));
                }
            }
            "textDocument/didChange" => {
                if let Ok(params) = serde_json::from_value::<DidChangeTextDocumentParams>(notification.params)
                {
                    let uri = params.text_document.uri;
                    let Some(document) = self.documents.get(uri.as_str()) else { return };
                    let text = apply_changes(&document.text, params.content_changes);
                    self.set_text(uri, params.text_document.version, Arc::from(text));
                }
            }
            "textDocument/didSave" => {
                if let Ok(params) = serde_json::from_value::<DidSaveTextDocumentParams>(notification.params) {
                    let uri = params.text_document.uri;
                    if let Some(document) = self.documents.get(uri.as_str()) {
                        let text = params.text.map(Arc::from).unwrap_or_else(|| Arc::clone(&document.text));
                        let version = document.version;
                        self.set_text(uri, version, text);
                    }
                }
            }
            "textDocument/didClose" => {
                if let Ok(params) = serde_json::from_value::<DidCloseTextDocumentParams>(notification.params)
                {
                    self.close(params.text_document.uri);
                }
            }
            "$/cancelRequest" => {
                if let Ok(params) = serde_json::from_value::<CancelParams>(notification.params) {
                    let id: RequestId = match params.id {
                        lsp_types::NumberOrString::Number(n) => n.into(),
                        lsp_types::NumberOrString::String(s) => s.into(),
                    };
                    if let Some(index) = self.pending.iter().position(|p| p.request.id == id) {
                        let pending = self.pending.remove(index);
                        self.respond_error(pending.request.id, ErrorCode::RequestCanceled, "cancelled");
                    }
                }
            }
            // `initialized`, `$/setTrace`, configuration changes, …: nothing to do.
            _ => {}
        }
    }

    /// A new text for a document (open, change or save): queue its analysis.
    fn set_text(&mut self, uri: Uri, version: i32, text: Arc<str>) {
        let read_only = self.stdlib.as_ref().is_some_and(|stdlib| stdlib.is(&uri));
        let document = self.documents.entry(uri.as_str().to_string()).or_insert_with(|| Document {
            version,
            text: Arc::clone(&text),
            snapshot: None,
            failed: None,
            read_only,
        });
        document.version = version;
        document.text = Arc::clone(&text);
        document.failed = None;
        self.scheduler.submit(Job { uri, version, text, read_only });
    }

    fn close(&mut self, uri: Uri) {
        self.scheduler.forget(&uri);
        self.documents.remove(uri.as_str());
        let (closed, kept): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.pending).into_iter().partition(|p| p.uri.as_str() == uri.as_str());
        self.pending = kept;
        for pending in closed {
            self.respond_error(pending.request.id, ErrorCode::ContentModified, "the document was closed");
        }
        self.publish(uri, Vec::new(), None);
    }

    fn on_analyzed(&mut self, analyzed: Analyzed) {
        let Analyzed { uri, version, outcome } = analyzed;
        let Some(document) = self.documents.get_mut(uri.as_str()) else { return };
        if document.version != version {
            // A newer text arrived while this one was being checked: its analysis is queued.
            return;
        }
        match outcome {
            Ok(snapshot) => {
                document.snapshot = Some(Arc::clone(&snapshot));
                document.failed = None;
                self.publish(uri.clone(), snapshot.diagnostics.clone(), Some(version));
                self.answer_pending(&uri, Some(&snapshot));
            }
            Err(message) => {
                document.failed = Some(message);
                self.answer_pending(&uri, None);
            }
        }
    }

    /// Answer the requests that waited for `uri`'s analysis (`None`: the analysis failed).
    fn answer_pending(&mut self, uri: &Uri, snapshot: Option<&Arc<Snapshot>>) {
        let (ready, waiting): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.pending).into_iter().partition(|p| p.uri.as_str() == uri.as_str());
        self.pending = waiting;
        for pending in ready {
            match snapshot {
                Some(snapshot) => self.answer(pending.request, snapshot),
                None => self.respond_error(
                    pending.request.id,
                    ErrorCode::InternalError,
                    "the analysis of this document failed (see the server log)",
                ),
            }
        }
    }

    fn publish(&self, uri: Uri, diagnostics: Vec<lsp_types::Diagnostic>, version: Option<i32>) {
        let params = lsp_types::PublishDiagnosticsParams { uri, diagnostics, version };
        self.send(Notification::new("textDocument/publishDiagnostics".to_string(), params));
    }
}

/// The text after a `didChange`. The server asks for full sync, so each change is normally the
/// whole text; a client that sends ranged (incremental) changes anyway is served too.
fn apply_changes(text: &str, changes: Vec<lsp_types::TextDocumentContentChangeEvent>) -> String {
    let mut text = text.to_string();
    for change in changes {
        match change.range {
            None => text = change.text,
            Some(range) => {
                let lines = super::position::LineIndex::new(&text);
                let start = lines.offset(&text, range.start);
                let end = lines.offset(&text, range.end).max(start);
                text.replace_range(start..end, &change.text);
            }
        }
    }
    text
}

/// The text of a panic payload (`panic!("…")` gives a `&str` or a `String`).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_string()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "a panic with no message".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn server() -> (Server, lsp_server::Connection) {
        let (server_side, client_side) = lsp_server::Connection::memory();
        (Server::new(server_side, None), client_side)
    }

    fn next_response(client: &lsp_server::Connection) -> Response {
        match client.receiver.recv_timeout(std::time::Duration::from_secs(5)) {
            Ok(Message::Response(response)) => response,
            other => panic!("expected a response, got {other:?}"),
        }
    }

    #[test]
    #[allow(clippy::panic)]
    fn a_panicking_handler_becomes_an_internal_error_response() {
        let (server, client) = server();
        server.answer_with(RequestId::from(7), "textDocument/hover", || panic!("boom"));
        let response = next_response(&client);
        assert_eq!(response.id, RequestId::from(7));
        let error = response.response_result.err().map(|e| (e.code, e.message));
        assert_eq!(
            error,
            Some((ErrorCode::InternalError as i32, "internal error in `textDocument/hover`: boom".into()))
        );
    }

    #[test]
    fn unknown_requests_get_method_not_found() {
        let (mut server, client) = server();
        server.on_request(Request::new(
            RequestId::from(1),
            "policyc/nothing".into(),
            serde_json::Value::Null,
        ));
        let response = next_response(&client);
        assert_eq!(response.response_result.err().map(|e| e.code), Some(ErrorCode::MethodNotFound as i32));
    }

    #[test]
    fn ranged_changes_are_applied_in_order_and_full_ones_replace_the_text() {
        use lsp_types::{Position, Range, TextDocumentContentChangeEvent};
        let ranged = |line, from, to, text: &str| TextDocumentContentChangeEvent {
            range: Some(Range::new(Position::new(line, from), Position::new(line, to))),
            range_length: None,
            text: text.to_string(),
        };
        let text =
            apply_changes("entity café: Objct\n", vec![ranged(0, 13, 18, "Object"), ranged(0, 7, 11, "tea")]);
        assert_eq!(text, "entity tea: Object\n");
        let full = TextDocumentContentChangeEvent { range: None, range_length: None, text: "type A".into() };
        assert_eq!(apply_changes("anything", vec![full, ranged(0, 6, 6, "B")]), "type AB");
    }

    #[test]
    fn a_newer_version_replaces_the_queued_one() {
        let scheduler = Scheduler::default();
        let uri: Uri = match "file:///a.pol".parse() {
            Ok(uri) => uri,
            Err(err) => panic!("{err}"),
        };
        for version in 1..=3 {
            scheduler.submit(Job { uri: uri.clone(), version, text: Arc::from("type A"), read_only: false });
        }
        let job = scheduler.next_job().map(|job| job.version);
        assert_eq!(job, Some(3));
        scheduler.stop();
        assert!(scheduler.next_job().is_none());
    }

    #[test]
    fn a_stale_analysis_is_dropped_unpublished() {
        let (mut server, client) = server();
        let uri: Uri = match "file:///a.pol".parse() {
            Ok(uri) => uri,
            Err(err) => panic!("{err}"),
        };
        server.set_text(uri.clone(), 1, Arc::from("type A\n"));
        server.set_text(uri.clone(), 2, Arc::from("type B\n"));
        let stale = Snapshot::analyze(uri.clone(), 1, "type A\n", None, false);
        server.on_analyzed(Analyzed { uri: uri.clone(), version: 1, outcome: Ok(Arc::new(stale)) });
        assert!(client.receiver.try_recv().is_err(), "nothing is published for version 1");
        let fresh = Snapshot::analyze(uri.clone(), 2, "type B\n", None, false);
        server.on_analyzed(Analyzed { uri, version: 2, outcome: Ok(Arc::new(fresh)) });
        match client.receiver.try_recv() {
            Ok(Message::Notification(n)) => {
                assert_eq!(n.method, "textDocument/publishDiagnostics");
                assert_eq!(n.params["version"], 2);
            }
            other => panic!("expected the publication of version 2, got {other:?}"),
        }
    }
}
