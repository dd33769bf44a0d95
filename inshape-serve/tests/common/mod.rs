//! HTTP helpers for the server's tests: a client that returns every status
//! as a value, and multipart bodies written out by hand.

#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Duration;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate sits in the repository")
        .to_path_buf()
}

/// A client that treats every status as an answer.
pub fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(300)))
        .build()
        .into()
}

/// A response's status, content type and body.
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub content_type: String,
    pub body: String,
}

impl Answer {
    /// The body as JSON (panics if it is not).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.body))
    }
}

fn answer(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Answer {
    let mut r = r.expect("the request reaches the server");
    let content_type = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let status = r.status().as_u16();
    let body = r
        .body_mut()
        .with_config()
        .limit(64 << 20)
        .read_to_string()
        .expect("a text body");
    Answer {
        status,
        content_type,
        body,
    }
}

/// POST `body` with `content_type`.
pub fn post(url: &str, content_type: &str, body: &[u8]) -> Answer {
    answer(
        agent()
            .post(url)
            .header("Content-Type", content_type)
            .send(body),
    )
}

/// GET `url`.
pub fn get(url: &str) -> Answer {
    answer(agent().get(url).call())
}

/// One multipart field: name, file name (for files) and content.
pub struct Field<'a> {
    pub name: &'a str,
    pub file_name: Option<&'a str>,
    pub content: Vec<u8>,
}

impl<'a> Field<'a> {
    pub fn text(name: &'a str, value: &str) -> Self {
        Self {
            name,
            file_name: None,
            content: value.as_bytes().to_vec(),
        }
    }

    pub fn file(name: &'a str, file_name: &'a str, content: Vec<u8>) -> Self {
        Self {
            name,
            file_name: Some(file_name),
            content,
        }
    }
}

/// The boundary of the multipart bodies built here.
pub const BOUNDARY: &str = "inshape-test-boundary-7d1f";

/// A multipart/form-data body of `fields`.
pub fn multipart(fields: &[Field]) -> Vec<u8> {
    let mut out = Vec::new();
    for f in fields {
        out.extend_from_slice(format!("--{BOUNDARY}\r\n").as_bytes());
        match f.file_name {
            Some(file) => out.extend_from_slice(
                format!(
                    "Content-Disposition: form-data; name=\"{}\"; filename=\"{file}\"\r\nContent-Type: application/octet-stream\r\n\r\n",
                    f.name
                )
                .as_bytes(),
            ),
            None => out.extend_from_slice(
                format!("Content-Disposition: form-data; name=\"{}\"\r\n\r\n", f.name).as_bytes(),
            ),
        }
        out.extend_from_slice(&f.content);
        out.extend_from_slice(b"\r\n");
    }
    out.extend_from_slice(format!("--{BOUNDARY}--\r\n").as_bytes());
    out
}

/// POST a multipart form.
pub fn post_form(url: &str, fields: &[Field]) -> Answer {
    post(
        url,
        &format!("multipart/form-data; boundary={BOUNDARY}"),
        &multipart(fields),
    )
}

/// Every shipped spec: its path and text.
pub fn shipped_specs() -> Vec<(PathBuf, String)> {
    let mut specs: Vec<(PathBuf, String)> = std::fs::read_dir(root().join("specs"))
        .expect("specs/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("spec text");
            (p, text)
        })
        .collect();
    specs.sort();
    specs
}
