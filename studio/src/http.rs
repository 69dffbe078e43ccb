//! HTTP plumbing over tiny_http: the API's error type (a status and a message, sent as
//! JSON), responses, bounded request bodies and query strings. A malformed request is a
//! 4xx with a message; a bug in a handler is caught and answered 500, never a dead worker.

use serde::Serialize;
use std::io::Read;
use tiny_http::{Header, Request, Response, StatusCode};

/// An API failure: the HTTP status and what the page shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    pub status: u16,
    pub message: String,
}

impl ApiError {
    pub fn new(status: u16, message: impl Into<String>) -> Self {
        ApiError {
            status,
            message: message.into(),
        }
    }
    pub fn bad(m: impl Into<String>) -> Self {
        Self::new(400, m)
    }
    pub fn forbidden(m: impl Into<String>) -> Self {
        Self::new(403, m)
    }
    pub fn not_found(m: impl Into<String>) -> Self {
        Self::new(404, m)
    }
    pub fn too_large(m: impl Into<String>) -> Self {
        Self::new(413, m)
    }
    /// Well-formed request, bad content (a malformed scene file).
    pub fn unprocessable(m: impl Into<String>) -> Self {
        Self::new(422, m)
    }
    pub fn busy(m: impl Into<String>) -> Self {
        Self::new(429, m)
    }
    pub fn internal(m: impl Into<String>) -> Self {
        Self::new(500, m)
    }
}

/// What a handler answers: bytes with a content type.
pub struct Reply {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
    /// `Content-Disposition: attachment; filename=…` for downloads.
    pub download: Option<String>,
}

impl Reply {
    pub fn json<T: Serialize>(v: &T) -> Reply {
        match serde_json::to_vec(v) {
            Ok(body) => Reply::bytes("application/json", body),
            Err(e) => Reply::error(&ApiError::internal(format!("JSON: {e}"))),
        }
    }
    pub fn bytes(content_type: &'static str, body: Vec<u8>) -> Reply {
        Reply {
            status: 200,
            content_type,
            body,
            download: None,
        }
    }
    pub fn error(e: &ApiError) -> Reply {
        let body = serde_json::json!({ "error": e.message })
            .to_string()
            .into_bytes();
        Reply {
            status: e.status,
            ..Reply::bytes("application/json", body)
        }
    }
    fn into_response(self) -> Response<std::io::Cursor<Vec<u8>>> {
        let mut r = Response::from_data(self.body).with_status_code(StatusCode(self.status));
        let mut add = |k: &str, v: &str| {
            if let Ok(h) = Header::from_bytes(k.as_bytes(), v.as_bytes()) {
                r.add_header(h);
            }
        };
        add("Content-Type", self.content_type);
        add("Cache-Control", "no-store");
        add("X-Content-Type-Options", "nosniff");
        if let Some(name) = &self.download {
            add(
                "Content-Disposition",
                &format!("attachment; filename=\"{name}\""),
            );
        }
        r
    }
}

/// One request as the handlers see it: method, path, query and the body (read up to the
/// limit).
pub struct Req {
    pub method: String,
    pub path: String,
    pub query: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Req {
    /// The request's parts; a body over `max_body` bytes is a 413.
    pub fn read(r: &mut Request, max_body: usize) -> Result<Req, ApiError> {
        let url = r.url().to_string();
        let (path, q) = url.split_once('?').unwrap_or((&url, ""));
        if let Some(len) = r.body_length() {
            if len > max_body {
                return Err(ApiError::too_large(format!(
                    "request body of {len} bytes: the limit is {max_body}"
                )));
            }
        }
        let mut body = Vec::new();
        r.as_reader()
            .take(max_body as u64 + 1)
            .read_to_end(&mut body)
            .map_err(|e| ApiError::bad(format!("reading the request body: {e}")))?;
        if body.len() > max_body {
            return Err(ApiError::too_large(format!(
                "request body over the limit of {max_body} bytes"
            )));
        }
        Ok(Req {
            method: r.method().as_str().to_ascii_uppercase(),
            path: percent_decode(path),
            query: q
                .split('&')
                .filter(|s| !s.is_empty())
                .map(|kv| {
                    let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
                    (percent_decode(k), percent_decode(&v.replace('+', " ")))
                })
                .collect(),
            body,
        })
    }

    pub fn param(&self, key: &str) -> Option<&str> {
        self.query
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The body as JSON of type `T` (a 400 naming what is wrong otherwise).
    pub fn json<T: serde::de::DeserializeOwned>(&self) -> Result<T, ApiError> {
        serde_json::from_slice(&self.body).map_err(|e| ApiError::bad(format!("request JSON: {e}")))
    }
}

/// `%XX` decoded (invalid escapes kept as written; invalid UTF-8 replaced).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Answer one request with `handle`; panics become 500s. Errors writing the answer (a
/// client that went away) are ignored.
pub fn serve_one(mut r: Request, max_body: usize, handle: &(dyn Fn(&Req) -> Reply + Sync)) {
    let reply = match Req::read(&mut r, max_body) {
        Err(e) => Reply::error(&e),
        Ok(req) => match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| handle(&req))) {
            Ok(reply) => reply,
            Err(p) => {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                Reply::error(&ApiError::internal(format!(
                    "internal error (a bug in morpho studio): {msg}"
                )))
            }
        },
    };
    let _ = r.respond(reply.into_response());
}
