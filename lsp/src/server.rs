//! The server: initialization, the message loop, document sync and the
//! dispatch of requests to the feature modules.

use crate::world::{Idx, World};
use crate::{actions, complete, demos, diagnostics, hover, nav, outline, search, tokens};
use bladec_compiler::fmt::{format_file, FormatOptions};
use lsp_server::{ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::*;
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::io::{BufRead, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// Files bigger than this on disk are not loaded from the workspace scan.
const MAX_FILE_BYTES: u64 = 8 << 20;
/// At most this many files are loaded from the workspace folders.
const MAX_FILES: usize = 5000;

struct Failure {
    code: i32,
    message: String,
}

impl Failure {
    fn invalid(message: impl Into<String>) -> Self {
        Failure { code: ErrorCode::InvalidParams as i32, message: message.into() }
    }
}

/// A request's result as JSON text: serialised straight from the answer's
/// types, never through a `serde_json::Value` tree (a tree of maps costs
/// many allocations per symbol or token; on a 5 MB document's outline that
/// was seconds).
type Answer = Result<String, Failure>;

/// A message to send: one of `lsp_server`'s, or the answer to a request
/// whose result is already JSON text.
enum Outgoing {
    Message(Message),
    Result { id: lsp_server::RequestId, json: String },
}

impl From<Response> for Outgoing {
    fn from(r: Response) -> Self {
        Outgoing::Message(r.into())
    }
}

impl Outgoing {
    fn write(self, output: &mut dyn Write) -> std::io::Result<()> {
        match self {
            Outgoing::Message(m) => m.write(&mut &mut *output),
            Outgoing::Result { id, json } => {
                // Written in pieces: a copy of a large result (an outline of
                // 60 MB) into one body string would cost as much again.
                let id = serde_json::to_string(&id)?;
                let head = format!("{{\"jsonrpc\":\"2.0\",\"id\":{id},\"result\":");
                write!(output, "Content-Length: {}\r\n\r\n{head}", head.len() + json.len() + 1)?;
                output.write_all(json.as_bytes())?;
                output.write_all(b"}")
            }
        }
    }
}

pub struct Server {
    world: World,
    /// Messages to send once the current one is handled.
    outbox: Vec<Outgoing>,
    /// The diagnostics last sent for each open file.
    published: HashMap<Idx, Vec<Diagnostic>>,
    snippets: bool,
    /// Lets tests trigger a panic inside a request (`bladec/crash`).
    allow_crash: bool,
    /// The client can be asked to watch files (demos, `bladec.toml`).
    can_watch: bool,
    /// Log lines already sent (a bad demo is reported once, not per edit).
    logged: HashSet<String>,
    /// The `bladec.toml` files whose last published diagnostics were not empty.
    configs: HashSet<Url>,
}

fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        text_document_sync: Some(TextDocumentSyncCapability::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::INCREMENTAL),
            save: Some(TextDocumentSyncSaveOptions::Supported(true)),
            ..TextDocumentSyncOptions::default()
        })),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(RenameOptions { prepare_provider: Some(true), work_done_progress_options: WorkDoneProgressOptions::default() })),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec!["(".into(), ":".into(), "?".into(), "-".into()]),
            ..CompletionOptions::default()
        }),
        document_symbol_provider: Some(OneOf::Left(true)),
        workspace_symbol_provider: Some(OneOf::Left(true)),
        document_formatting_provider: Some(OneOf::Left(true)),
        code_action_provider: Some(CodeActionProviderCapability::Simple(true)),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(SemanticTokensOptions {
            legend: tokens::legend(),
            full: Some(SemanticTokensFullOptions::Bool(true)),
            range: None,
            work_done_progress_options: WorkDoneProgressOptions::default(),
        })),
        ..ServerCapabilities::default()
    }
}

/// How a session ended, for the exit code (the protocol asks for 0 after
/// `shutdown` then `exit`, 1 otherwise).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// `exit` after `shutdown`.
    Clean,
    /// `exit` without `shutdown`.
    ExitWithoutShutdown,
    /// The input ended without `exit` (the client is gone).
    InputClosed,
}

impl Ending {
    /// The exit code the protocol gives this ending.
    pub fn exit_code(self) -> u8 {
        if self == Ending::Clean {
            0
        } else {
            1
        }
    }
}

/// Serves one client over standard input, writing to `output` (the
/// caller's standard output) until `exit`.
pub fn run_stdio(output: &mut dyn Write) -> Result<Ending, String> {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    serve(&mut input, output)
}

/// Serves one client: reads JSON-RPC messages (Content-Length framing,
/// read defensively by `framing`) from `input` and answers on `output`, on
/// the calling thread. Returns at `exit` or at the end of the input; a bad
/// frame is answered with an error and the session goes on.
pub fn serve(input: &mut dyn BufRead, output: &mut dyn Write) -> Result<Ending, String> {
    let mut server: Option<Server> = None;
    let mut shut_down = false;
    loop {
        let msg = match crate::framing::read(input) {
            Ok(Some(crate::framing::Frame::Message(m))) => m,
            Ok(Some(crate::framing::Frame::Bad { id, code, message })) => {
                let answer = serde_json::json!({"jsonrpc": "2.0", "id": id, "error": {"code": code, "message": message}});
                write_raw(output, &answer)?;
                continue;
            }
            Ok(None) => return Ok(Ending::InputClosed),
            Err(e) => return Err(format!("cannot read a message: {e}")),
        };
        let mut outbox = Vec::new();
        match (msg, server.as_mut()) {
            (Message::Notification(n), _) if n.method == notification::Exit::METHOD => {
                return Ok(if shut_down { Ending::Clean } else { Ending::ExitWithoutShutdown });
            }
            (Message::Request(req), Some(_)) if req.method == request::Initialize::METHOD => outbox.push(
                Response::new_err(
                    req.id,
                    ErrorCode::InvalidRequest as i32,
                    "the server is already initialized: `initialize` may be sent only once".to_string(),
                )
                .into(),
            ),
            (Message::Request(req), None) if req.method == request::Initialize::METHOD => match serde_json::from_value::<InitializeParams>(req.params) {
                Ok(init) => {
                    let result = InitializeResult {
                        capabilities: capabilities(),
                        server_info: Some(ServerInfo { name: "bladec".to_string(), version: Some(env!("CARGO_PKG_VERSION").to_string()) }),
                    };
                    outbox.push(Response::new_ok(req.id, result).into());
                    let mut s = Server::new(&init);
                    s.scan(&init);
                    outbox.append(&mut s.outbox);
                    server = Some(s);
                }
                Err(e) => outbox.push(Response::new_err(req.id, ErrorCode::InvalidParams as i32, format!("bad initialize parameters: {e}")).into()),
            },
            (Message::Request(req), None) => {
                outbox.push(Response::new_err(req.id, ErrorCode::ServerNotInitialized as i32, "the server is not initialized yet".to_string()).into())
            }
            (Message::Request(req), Some(_)) if shut_down => {
                outbox.push(Response::new_err(req.id, ErrorCode::InvalidRequest as i32, "the server is shutting down".to_string()).into())
            }
            (Message::Request(req), Some(_)) if req.method == request::Shutdown::METHOD => {
                shut_down = true;
                outbox.push(Response::new_ok(req.id, ()).into());
            }
            (Message::Request(req), Some(s)) => {
                s.request(req);
                outbox.append(&mut s.outbox);
            }
            (Message::Notification(n), Some(s)) if !shut_down => {
                s.notification(n);
                outbox.append(&mut s.outbox);
            }
            (Message::Notification(_) | Message::Response(_), _) => {}
        }
        for m in outbox {
            m.write(output).map_err(|e| format!("cannot write a message: {e}"))?;
        }
        output.flush().map_err(|e| format!("cannot write a message: {e}"))?;
    }
}

/// Whether an incremental change's range lies in the document: its start
/// not after its end, and its lines existing (a position one line past the
/// end, at column 0, is the end of the text). Columns past a line's end
/// are the line's end, as the protocol says.
fn applicable(lines: &crate::lines::Lines, r: Range) -> Result<(), String> {
    let key = |p: Position| (p.line, p.character);
    if key(r.start) > key(r.end) {
        return Err(format!("a change's range ends ({}:{}) before it starts ({}:{})", r.end.line, r.end.character, r.start.line, r.start.character));
    }
    let n = lines.line_count() as u32;
    let inside = |p: Position| p.line < n || (p.line == n && p.character == 0);
    if !inside(r.end) {
        return Err(format!("a change at line {} of a document of {n} lines could not be applied", r.end.line + 1));
    }
    Ok(())
}

/// The diagnostic on a document whose server copy may have diverged.
fn out_of_sync_diagnostic(why: &str) -> Diagnostic {
    Diagnostic {
        range: Range::default(),
        severity: Some(DiagnosticSeverity::ERROR),
        source: Some("bladec".into()),
        message: format!("bladec's copy of this document may differ from the editor's ({why}); the diagnostics below may be wrong: close and reopen the file to resynchronise"),
        ..Diagnostic::default()
    }
}

/// Writes one JSON-RPC message that `lsp_server` has no type for (an
/// error answer to an unreadable frame, whose id may be `null`).
fn write_raw(output: &mut dyn Write, v: &Value) -> Result<(), String> {
    let body = v.to_string();
    write!(output, "Content-Length: {}\r\n\r\n{body}", body.len()).and_then(|()| output.flush()).map_err(|e| format!("cannot write a message: {e}"))
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "panic".to_string())
}

fn params<P: serde::de::DeserializeOwned>(v: Value) -> Result<P, Failure> {
    serde_json::from_value(v).map_err(|e| Failure::invalid(format!("bad parameters: {e}")))
}

fn to_value(v: impl serde::Serialize) -> Answer {
    to_json_sized(v, 0)
}

/// [`to_value`] into a buffer of `capacity` bytes, a guess of the answer's
/// size: a large answer grown by doubling is copied a dozen times and
/// faults in fresh pages at each step, which was most of an outline's time.
fn to_json_sized(v: impl serde::Serialize, capacity: usize) -> Answer {
    let internal = |message: String| Failure { code: ErrorCode::InternalError as i32, message };
    let mut buf = Vec::with_capacity(capacity);
    serde_json::to_writer(&mut buf, &v).map_err(|e| internal(e.to_string()))?;
    String::from_utf8(buf).map_err(|e| internal(e.to_string()))
}

/// At most this many directory entries are looked at (a workspace opened
/// at `/` or `$HOME` must not stall the start-up).
const MAX_ENTRIES: usize = 200_000;

/// `.bpddl` and `.pddl` files under `dir`, depth-first, skipping hidden and build folders.
fn collect(dir: &Path, out: &mut Vec<std::path::PathBuf>, depth: usize, budget: &mut usize) {
    if depth > 12 || out.len() >= MAX_FILES || *budget == 0 {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().take(*budget).map(|e| e.path()).collect();
    *budget -= entries.len();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') || name == "target" || name == "node_modules" {
            continue;
        }
        if p.is_dir() {
            collect(&p, out, depth + 1, budget);
        } else if matches!(p.extension().and_then(|e| e.to_str()), Some("bpddl" | "pddl")) && out.len() < MAX_FILES {
            out.push(p);
        }
    }
}

fn read_small(path: &Path) -> Option<String> {
    String::from_utf8(read_regular(path, MAX_FILE_BYTES).ok()?).ok()
}

/// Reads a regular file of at most `cap` bytes. A FIFO named in
/// `bladec.toml` would block the server forever and a device such as
/// `/dev/zero` never ends, so only regular files are opened, and the cap
/// is enforced on what is read, not on the size the file system reports.
pub(crate) fn read_regular(path: &Path, cap: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let not_regular = || std::io::Error::other("not a regular file (a pipe, a device or a folder); bladec reads only regular files");
    if !std::fs::metadata(path)?.is_file() {
        return Err(not_regular());
    }
    let file = std::fs::File::open(path)?;
    if !file.metadata()?.is_file() {
        return Err(not_regular());
    }
    let mut bytes = Vec::new();
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(std::io::Error::other(format!("larger than {} MiB", cap >> 20)));
    }
    Ok(bytes)
}

impl Server {
    fn new(init: &InitializeParams) -> Self {
        let snippets = init
            .capabilities
            .text_document
            .as_ref()
            .and_then(|t| t.completion.as_ref())
            .and_then(|c| c.completion_item.as_ref())
            .and_then(|i| i.snippet_support)
            .unwrap_or(false);
        Server {
            world: World::new(),
            outbox: Vec::new(),
            published: HashMap::new(),
            snippets,
            allow_crash: std::env::var_os("BLADEC_LSP_ALLOW_CRASH").is_some(),
            can_watch: init
                .capabilities
                .workspace
                .as_ref()
                .and_then(|w| w.did_change_watched_files.as_ref())
                .and_then(|w| w.dynamic_registration)
                .unwrap_or(false),
            logged: HashSet::new(),
            configs: HashSet::new(),
        }
    }

    /// Loads the domain and problem files of the workspace folders, so a
    /// problem finds its domain without the domain being open.
    #[allow(deprecated)] // root_uri: older clients send only that
    fn scan(&mut self, init: &InitializeParams) {
        let mut roots: Vec<Url> = init.workspace_folders.iter().flatten().map(|f| f.uri.clone()).collect();
        if roots.is_empty() {
            roots.extend(init.root_uri.clone());
        }
        let mut paths = Vec::new();
        let mut budget = MAX_ENTRIES;
        for root in roots {
            if let Ok(dir) = root.to_file_path() {
                collect(&dir, &mut paths, 0, &mut budget);
            }
        }
        for p in paths {
            if let (Some(text), Ok(uri)) = (read_small(&p), Url::from_file_path(&p)) {
                self.world.set(&uri, text);
            }
        }
        self.log(MessageType::INFO, format!("bladec: {} BPDDL/PDDL files in the workspace", self.world.files.len()));
    }

    fn send(&mut self, msg: impl Into<Message>) {
        self.outbox.push(Outgoing::Message(msg.into()));
    }

    fn send_diagnostics(&mut self, uri: Url, diagnostics: Vec<Diagnostic>) {
        self.send(Notification::new(notification::PublishDiagnostics::METHOD.to_string(), PublishDiagnosticsParams { uri, diagnostics, version: None }));
    }

    fn log(&mut self, typ: MessageType, message: String) {
        self.send(Notification::new(notification::LogMessage::METHOD.to_string(), LogMessageParams { typ, message }));
    }

    /// Logs `message` unless it was logged before (the memory of what was
    /// logged is bounded: past it, a message may come again).
    fn log_once(&mut self, typ: MessageType, message: String) {
        if self.logged.len() >= 10_000 {
            self.logged.clear();
        }
        if self.logged.insert(message.clone()) {
            self.log(typ, message);
        }
    }

    fn request(&mut self, req: Request) {
        let (id, method) = (req.id.clone(), req.method.clone());
        let answer = catch_unwind(AssertUnwindSafe(|| self.handle(req)));
        let response = match answer {
            Ok(Ok(json)) => {
                self.outbox.push(Outgoing::Result { id, json });
                return;
            }
            Ok(Err(f)) => Response::new_err(id, f.code, f.message),
            Err(p) => {
                let message = format!("internal error in `{method}`: {}", panic_text(&*p));
                self.log(MessageType::ERROR, message.clone());
                Response::new_err(id, ErrorCode::InternalError as i32, message)
            }
        };
        self.send(response);
    }

    fn notification(&mut self, n: Notification) {
        let method = n.method.clone();
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| self.notify(n))) {
            self.log(MessageType::ERROR, format!("internal error in `{method}`: {}", panic_text(&*p)));
        }
    }

    fn file(&self, doc: &TextDocumentIdentifier) -> Result<Idx, Failure> {
        self.world.lookup(&doc.uri).ok_or_else(|| Failure::invalid(format!("unknown document {}", doc.uri)))
    }

    fn at(&self, p: &TextDocumentPositionParams) -> Result<(Idx, u32), Failure> {
        let i = self.file(&p.text_document)?;
        Ok((i, self.world.offset(i, p.position)))
    }

    fn handle(&mut self, req: Request) -> Answer {
        let w = &self.world;
        match req.method.as_str() {
            request::HoverRequest::METHOD => {
                let p: HoverParams = params(req.params)?;
                let (i, off) = self.at(&p.text_document_position_params)?;
                let answer = hover::hover(w, i, off).map(|(span, text)| Hover {
                    contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value: text }),
                    range: Some(w.lines(i).range(w.text(i), span.start, span.end)),
                });
                to_value(answer)
            }
            request::GotoDefinition::METHOD => {
                let p: GotoDefinitionParams = params(req.params)?;
                let (i, off) = self.at(&p.text_document_position_params)?;
                to_value(GotoDefinitionResponse::Array(nav::definition(w, i, off)))
            }
            request::References::METHOD => {
                let p: ReferenceParams = params(req.params)?;
                let (i, off) = self.at(&p.text_document_position)?;
                to_value(nav::references(w, i, off, p.context.include_declaration))
            }
            request::PrepareRenameRequest::METHOD => {
                let p: TextDocumentPositionParams = params(req.params)?;
                let (i, off) = self.at(&p)?;
                nav::prepare(w, i, off).map_err(Failure::invalid).and_then(|r| to_value(PrepareRenameResponse::Range(r)))
            }
            request::Rename::METHOD => {
                let p: RenameParams = params(req.params)?;
                let (i, off) = self.at(&p.text_document_position)?;
                nav::rename(w, i, off, &p.new_name).map_err(Failure::invalid).and_then(to_value)
            }
            request::Completion::METHOD => {
                let p: CompletionParams = params(req.params)?;
                let (i, off) = self.at(&p.text_document_position)?;
                to_value(CompletionResponse::Array(complete::complete(w, i, off, self.snippets)))
            }
            request::DocumentSymbolRequest::METHOD => {
                let p: DocumentSymbolParams = params(req.params)?;
                let i = self.file(&p.text_document)?;
                let symbols = outline::outline(w, i);
                let size = outline::json_size_hint(&symbols);
                to_json_sized(DocumentSymbolResponse::Nested(symbols), size)
            }
            request::WorkspaceSymbolRequest::METHOD => {
                let p: WorkspaceSymbolParams = params(req.params)?;
                to_value(WorkspaceSymbolResponse::Flat(search::symbols(w, &p.query)))
            }
            request::Formatting::METHOD => {
                let p: DocumentFormattingParams = params(req.params)?;
                let i = self.file(&p.text_document)?;
                let text = w.text(i);
                let opts = FormatOptions { indent: (p.options.tab_size as usize).clamp(1, 8), ..FormatOptions::default() };
                match format_file(w.files[i].source.file(&w.db), text, &opts) {
                    Ok(formatted) if formatted == text => to_value(Vec::<TextEdit>::new()),
                    Ok(formatted) => {
                        let range = w.lines(i).range(text, 0, text.len() as u32);
                        to_value(vec![TextEdit { range, new_text: formatted }])
                    }
                    Err(e) => {
                        // Never rewrite a file that does not parse (as `bladec fmt`).
                        self.log(MessageType::WARNING, format!("{}: {e}", w.files[i].uri));
                        to_value(Vec::<TextEdit>::new())
                    }
                }
            }
            request::SemanticTokensFullRequest::METHOD => {
                let p: SemanticTokensParams = params(req.params)?;
                let i = self.file(&p.text_document)?;
                to_value(SemanticTokensResult::Tokens(SemanticTokens { result_id: None, data: tokens::tokens(w, i) }))
            }
            request::CodeActionRequest::METHOD => {
                let p: CodeActionParams = params(req.params)?;
                let i = self.file(&p.text_document)?;
                to_value(actions::actions(w, i, p.range))
            }
            "bladec/crash" if self.allow_crash => {
                panic!("crash requested by the client (BLADEC_LSP_ALLOW_CRASH is set)")
            }
            m => Err(Failure { code: ErrorCode::MethodNotFound as i32, message: format!("unsupported request `{m}`") }),
        }
    }

    fn notify(&mut self, n: Notification) {
        match n.method.as_str() {
            notification::Initialized::METHOD => self.watch(),
            notification::DidSaveTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<DidSaveTextDocumentParams>(n.params) else {
                    return;
                };
                // Saving is when demos recorded meanwhile are picked up
                // (clients that cannot watch files send nothing else).
                if let Some(d) = self.world.lookup(&p.text_document.uri).and_then(|i| self.world.domain_file(i)) {
                    if self.world.demos.contains_key(&d) {
                        self.discover(d);
                    }
                }
                self.publish(None);
            }
            notification::DidOpenTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<DidOpenTextDocumentParams>(n.params) else {
                    self.log(MessageType::WARNING, "didOpen ignored: its parameters do not parse".into());
                    return;
                };
                let i = self.world.set(&p.text_document.uri, p.text_document.text);
                self.world.files[i].open = true;
                self.world.files[i].out_of_sync = None;
                self.publish(Some(i));
            }
            notification::DidChangeTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<DidChangeTextDocumentParams>(n.params) else {
                    self.log(MessageType::WARNING, "didChange ignored: its parameters do not parse".into());
                    return;
                };
                let Some(i) = self.world.lookup(&p.text_document.uri).filter(|&i| self.world.files[i].open) else {
                    self.log(MessageType::WARNING, format!("didChange for {}, which is not open, ignored", p.text_document.uri));
                    return;
                };
                let mut text = self.world.text(i).to_string();
                let mut out_of_sync = self.world.files[i].out_of_sync.take();
                // The first change applies to the text the database has indexed.
                let mut cached = Some(self.world.lines(i));
                for change in p.content_changes {
                    let known = cached.take();
                    match change.range {
                        // A copy that has diverged takes only whole texts.
                        Some(_) if out_of_sync.is_some() => {}
                        Some(r) => {
                            let lines = known.unwrap_or_else(|| std::sync::Arc::new(crate::lines::Lines::new(&text)));
                            match applicable(&lines, r) {
                                Ok(()) => {
                                    let (a, b) = (lines.offset(&text, r.start), lines.offset(&text, r.end));
                                    text.replace_range(a..b, &change.text);
                                }
                                Err(why) => out_of_sync = Some(why),
                            }
                        }
                        None => {
                            text = change.text;
                            out_of_sync = None;
                        }
                    }
                }
                if let Some(why) = &out_of_sync {
                    self.log_once(
                        MessageType::WARNING,
                        format!("{}: {why}; its diagnostics are marked until the editor sends the whole text", p.text_document.uri),
                    );
                }
                self.world.set(&p.text_document.uri, text);
                self.world.files[i].out_of_sync = out_of_sync;
                self.publish(Some(i));
            }
            notification::DidCloseTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<DidCloseTextDocumentParams>(n.params) else {
                    return;
                };
                let Some(i) = self.world.lookup(&p.text_document.uri) else {
                    return;
                };
                self.world.files[i].open = false;
                // Back to what is on disk (or out of the workspace when nothing is).
                match p.text_document.uri.to_file_path().ok().and_then(|path| read_small(&path)) {
                    Some(text) => {
                        self.world.set(&p.text_document.uri, text);
                    }
                    None => self.world.remove(i),
                }
                self.published.remove(&i);
                self.send_diagnostics(p.text_document.uri, vec![]);
                self.publish(None);
            }
            notification::DidChangeWatchedFiles::METHOD => {
                let Ok(p) = serde_json::from_value::<DidChangeWatchedFilesParams>(n.params) else {
                    return;
                };
                let mut demos_changed = false;
                for change in p.changes {
                    let path = change.uri.path();
                    if path.ends_with(".json") || path.ends_with(".jsonl") || path.ends_with(crate::config::FILE_NAME) {
                        demos_changed = true;
                        if change.typ == FileChangeType::DELETED && self.configs.remove(&change.uri) {
                            self.send_diagnostics(change.uri, vec![]);
                        }
                        continue;
                    }
                    if !(path.ends_with(".bpddl") || path.ends_with(".pddl")) {
                        continue;
                    }
                    let open = self.world.lookup(&change.uri).is_some_and(|i| self.world.files[i].open);
                    if open {
                        continue;
                    }
                    match change.uri.to_file_path().ok().and_then(|path| read_small(&path)) {
                        Some(text) => {
                            self.world.set(&change.uri, text);
                        }
                        None => {
                            if let Some(i) = self.world.lookup(&change.uri) {
                                self.world.remove(i);
                            }
                        }
                    }
                }
                if demos_changed {
                    let known: Vec<Idx> = self.world.demos.keys().copied().collect();
                    for d in known {
                        self.discover(d);
                    }
                }
                self.publish(None);
            }
            _ => {}
        }
    }

    /// (Re)reads the demos of domain file `d`; logs what is worth saying
    /// and publishes the diagnostics of the `bladec.toml` read.
    fn discover(&mut self, d: Idx) {
        let found = demos::discover(&mut self.world, d);
        for l in found.logs {
            self.log_once(MessageType::INFO, l);
        }
        let Some((config, text)) = found.config else {
            return;
        };
        let Ok(uri) = Url::from_file_path(&config.path) else {
            return;
        };
        let diags = demos::config_diagnostics(&config, &text);
        if diags.is_empty() && !self.configs.remove(&uri) {
            return;
        }
        if !diags.is_empty() {
            self.configs.insert(uri.clone());
        }
        self.send_diagnostics(uri, diags);
    }

    /// Asks the client to report changes of workspace files the server
    /// reads from disk: domains and problems, demos, `bladec.toml`.
    fn watch(&mut self) {
        if !self.can_watch {
            return;
        }
        let glob = |p: &str| FileSystemWatcher { glob_pattern: GlobPattern::String(p.to_string()), kind: None };
        let options = DidChangeWatchedFilesRegistrationOptions { watchers: vec![glob("**/*.{bpddl,pddl,json,jsonl}"), glob("**/bladec.toml")] };
        let registration = Registration {
            id: "bladec-watch".to_string(),
            method: notification::DidChangeWatchedFiles::METHOD.to_string(),
            register_options: serde_json::to_value(options).ok(),
        };
        self.send(Request::new(
            lsp_server::RequestId::from("bladec-watch".to_string()),
            request::RegisterCapability::METHOD.to_string(),
            RegistrationParams { registrations: vec![registration] },
        ));
    }

    /// Sends the diagnostics of `changed` and of every other open file
    /// whose diagnostics changed with it.
    fn publish(&mut self, changed: Option<Idx>) {
        let open: Vec<Idx> = (0..self.world.files.len()).filter(|&i| self.world.files[i].open).collect();
        for &i in &open {
            if self.world.domain_file(i) == Some(i) && !self.world.demos.contains_key(&i) {
                self.discover(i);
            }
        }
        for i in changed.into_iter().chain(open.into_iter().filter(|&i| Some(i) != changed)) {
            let mut diags = diagnostics::for_file(&self.world, i);
            if let Some(why) = &self.world.files[i].out_of_sync {
                diags.insert(0, out_of_sync_diagnostic(why));
            }
            let (found, logs) = demos::diagnostics(&self.world, i);
            diags.extend(found);
            for l in logs {
                self.log_once(MessageType::WARNING, l);
            }
            if Some(i) != changed && self.published.get(&i) == Some(&diags) {
                continue;
            }
            self.published.insert(i, diags.clone());
            let uri = self.world.files[i].uri.clone();
            self.send_diagnostics(uri, diags);
        }
    }
}
