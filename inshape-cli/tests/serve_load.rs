//! `inshape serve` under load and under hostile clients, on loopback only,
//! every loop bounded in count and time: concurrent clients within the queue
//! rules and memory back to idle; a 1 GB upload refused unread; a client
//! sending a byte a second holding up no one; malformed bodies, deep
//! nesting and path traversal answered 4xx, never a panic.

mod common;
#[path = "../../inshape-serve/tests/common/mod.rs"]
mod http;
mod serve_common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use http::{get, post, post_form, Field};
use serve_common::Served;

fn spec(name: &str) -> String {
    std::fs::read_to_string(common::spec_path(name)).unwrap()
}

/// The server is up and answers.
fn healthy(s: &mut Served) {
    assert!(s.alive(), "the server process ended");
    assert_eq!(get(&s.url("/api/health")).status, 200);
}

#[test]
fn sixty_four_clients_of_fifty_designs_each_and_memory_returns_to_idle() {
    let mut s = Served::start(&[]);
    let text = spec("two-hump-ei.toml");
    let url = s.url("/api/design?format=json");
    // Warm up (first allocations, thread pools), then the idle figure.
    for _ in 0..20 {
        assert_eq!(post(&url, "application/toml", text.as_bytes()).status, 200);
    }
    std::thread::sleep(Duration::from_secs(2));
    let idle = s.rss_kib().expect("/proc/PID/status");
    let expected = post(&url, "application/toml", text.as_bytes()).body;
    let started = Instant::now();
    let clients: Vec<_> = (0..64)
        .map(|_| {
            let (url, text, expected) = (url.clone(), text.clone(), expected.clone());
            std::thread::spawn(move || {
                let agent = http::agent();
                let mut waited_out = 0;
                for _ in 0..50 {
                    let t = Instant::now();
                    let mut r = agent
                        .post(&url)
                        .header("Content-Type", "application/toml")
                        .send(text.as_bytes())
                        .expect("an answer");
                    let status = r.status().as_u16();
                    let body = r.body_mut().read_to_string().unwrap();
                    match status {
                        200 => assert_eq!(body, expected),
                        // Refused only after waiting the queue's 5 s for a solver.
                        503 => {
                            assert!(
                                t.elapsed() >= Duration::from_millis(4900),
                                "503 after {:?}",
                                t.elapsed()
                            );
                            waited_out += 1;
                        }
                        other => panic!("status {other}: {body}"),
                    }
                }
                waited_out
            })
        })
        .collect();
    let refused: usize = clients.into_iter().map(|c| c.join().unwrap()).sum();
    let elapsed = started.elapsed();
    std::thread::sleep(Duration::from_secs(5));
    let after = s.rss_kib().unwrap();
    eprintln!(
        "3200 designs by 64 clients in {:.1} s ({refused} refused after the 5 s wait); RSS idle {idle} KiB, 5 s after {after} KiB",
        elapsed.as_secs_f64()
    );
    assert!(
        after <= idle + 10 * 1024,
        "RSS {after} KiB against {idle} KiB idle"
    );
    healthy(&mut s);
}

/// Writes `head` on a new connection and reads what comes back within
/// `wait` (the connection's first answer).
fn raw(s: &Served, head: &[u8], wait: Duration) -> (TcpStream, String) {
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.set_read_timeout(Some(wait)).unwrap();
    c.write_all(head).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + wait;
    while Instant::now() < deadline {
        match c.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                got.extend_from_slice(&buf[..n]);
                if got.windows(4).any(|w| w == b"\r\n\r\n") && got.len() > 60 {
                    break;
                }
            }
            Err(_) => break,
        }
    }
    (c, String::from_utf8_lossy(&got).into_owned())
}

#[test]
fn a_gigabyte_upload_is_refused_with_413_without_being_read() {
    let mut s = Served::start(&[]);
    let head = format!(
        "POST /api/tune HTTP/1.1\r\nHost: {}\r\nContent-Type: multipart/form-data; boundary=b\r\nContent-Length: {}\r\n\r\n",
        s.addr(),
        1u64 << 30
    );
    // Not one byte of the body is sent: the answer comes from the header alone.
    let started = Instant::now();
    let (_c, answer) = raw(&s, head.as_bytes(), Duration::from_secs(10));
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
    assert!(answer.contains("inshape::serve::too_large"), "{answer}");
    assert!(started.elapsed() < Duration::from_secs(5));
    // Chunked, without a length: read up to the cap (64 MiB), then refused.
    let mut c = TcpStream::connect(s.addr()).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    c.set_write_timeout(Some(Duration::from_secs(30))).unwrap();
    let head = format!(
        "POST /api/design HTTP/1.1\r\nHost: {}\r\nContent-Type: application/toml\r\nTransfer-Encoding: chunked\r\n\r\n",
        s.addr()
    );
    c.write_all(head.as_bytes()).unwrap();
    let chunk = vec![b'#'; 1 << 20];
    let mut sent = 0usize;
    let frame = [
        format!("{:x}\r\n", chunk.len()).into_bytes(),
        chunk,
        b"\r\n".to_vec(),
    ]
    .concat();
    // At most 1 GiB; the server stops reading at its cap.
    while sent < 1 << 30 {
        if c.write_all(&frame).is_err() {
            break;
        }
        sent += frame.len();
        if sent > 256 << 20 {
            panic!("the server read {sent} bytes past its 64 MiB cap");
        }
    }
    let mut answer = String::new();
    let _ = c.read_to_string(&mut answer);
    assert!(
        answer.is_empty() || answer.starts_with("HTTP/1.1 413"),
        "{answer}"
    );
    assert!(sent < 200 << 20, "sent {sent}");
    healthy(&mut s);
}

#[test]
fn a_client_sending_a_byte_a_second_holds_up_no_one() {
    let mut s = Served::start(&[]);
    let addr = s.addr();
    let slow = std::thread::spawn(move || {
        let mut c = TcpStream::connect(&addr).unwrap();
        let head =
            format!("POST /api/design HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 10\r\n\r\n");
        // At most 14 bytes, one a second: the server's 10 s header timeout
        // closes the connection before the header is complete.
        for byte in head.bytes().take(14) {
            if c.write_all(&[byte]).is_err() {
                return true;
            }
            std::thread::sleep(Duration::from_secs(1));
        }
        c.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
        let mut buf = [0u8; 256];
        // Closed (0 bytes or an error), or answered with a timeout status.
        !matches!(c.read(&mut buf), Ok(n) if n > 0 && !String::from_utf8_lossy(&buf[..n]).contains("408"))
    });
    std::thread::sleep(Duration::from_millis(1500));
    let text = spec("zv.toml");
    for _ in 0..20 {
        let t = Instant::now();
        let a = post(&s.url("/api/design"), "application/toml", text.as_bytes());
        assert_eq!(a.status, 200);
        assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    }
    assert!(
        slow.join().unwrap(),
        "the slow connection was held open past the header timeout"
    );
    healthy(&mut s);
}

#[test]
fn malformed_bodies_deep_nesting_and_traversal_get_4xx_never_a_panic() {
    let mut s = Served::start(&[]);
    let deep_json = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
    let deep_object = format!("{}1{}", "{\"a\":".repeat(10_000), "}".repeat(10_000));
    let deep_toml = format!("x = {}{}\n", "[".repeat(10_000), "]".repeat(10_000));
    let deep_inline = format!("x = {}1{}\n", "{a = ".repeat(10_000), "}".repeat(10_000));
    let deep_tables = format!("[{}]\nx = 1\n", vec!["a"; 10_000].join("."));
    let cases: Vec<(&str, &str, Vec<u8>)> = vec![
        ("/api/design", "application/json", b"{\"mode\": [".to_vec()),
        ("/api/design", "application/json", b"\xff\xfe".to_vec()),
        ("/api/design", "application/json", deep_json.into_bytes()),
        ("/api/design", "application/json", deep_object.into_bytes()),
        ("/api/design", "application/toml", deep_toml.into_bytes()),
        ("/api/design", "application/toml", deep_inline.into_bytes()),
        ("/api/design", "application/toml", deep_tables.into_bytes()),
        (
            "/api/designer",
            "application/toml",
            b"\x00\x01\x02".to_vec(),
        ),
        (
            "/api/plot",
            "application/toml",
            b"[[mode]]\nfrequency = nan\n".to_vec(),
        ),
        (
            "/api/tune",
            "multipart/form-data; boundary=b",
            b"--b\r\nContent-Disposition: form-data\r\n\r\nx".to_vec(),
        ),
        ("/api/tune", "multipart/form-data", b"--b\r\n".to_vec()),
        ("/api/tune", "application/json", b"{}".to_vec()),
        (
            "/api/check",
            "multipart/form-data; boundary=b",
            b"garbage".to_vec(),
        ),
        (
            "/api/spec/edit",
            "application/json",
            b"{\"text\": 1}".to_vec(),
        ),
        (
            "/api/spec/edit",
            "application/json",
            format!(
                "{{\"text\": \"a = 1\", \"changes\": [{{\"path\": [{}], \"value\": 1}}]}}",
                vec!["\"a\""; 10_000].join(",")
            )
            .into_bytes(),
        ),
    ];
    for (path, content_type, body) in cases {
        let a = post(&s.url(path), content_type, &body);
        assert!(
            (400..500).contains(&a.status),
            "{path} {content_type}: {} {}",
            a.status,
            a.body
        );
        healthy(&mut s);
    }
    // Path traversal: in the URL, and in an uploaded file's name, which is
    // only ever a label.
    for path in [
        "/assets/../../etc/passwd",
        "/assets/%2e%2e/%2e%2e/etc/passwd",
        "/..%2f..%2fetc%2fpasswd",
        "/assets/vendor/../../../Cargo.toml",
    ] {
        let (_c, answer) = raw(
            &s,
            format!("GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes(),
            Duration::from_secs(5),
        );
        assert!(answer.starts_with("HTTP/1.1 4"), "{path}: {answer}");
        assert!(!answer.contains("root:"), "{path}");
    }
    let a = post_form(
        &s.url("/api/tune"),
        &[Field::file(
            "file",
            "../../../../etc/passwd",
            b"root:x:0:0".to_vec(),
        )],
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let j = a.json();
    assert_eq!(j["file"], "passwd", "{j}");
    assert!(!a.body.contains("/etc/"), "{}", a.body);
    healthy(&mut s);
}
