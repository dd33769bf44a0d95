//! `inshape serve`: the designer, tuner and checker in a browser
//! (the `inshape-serve` crate; docs/serve.md).

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

use clap::Args;

use super::output::Output;
use super::{EXIT_FAILED, EXIT_OK, EXIT_USAGE};

#[derive(Debug, Args)]
#[command(after_help = "Examples:
  inshape serve                 # http://127.0.0.1:8731/ on this machine only
  inshape serve --port 9000 --open
  inshape serve --bind 0.0.0.0  # reachable from other machines: says so

Every request runs under --timeout (default 120 s), one solve per core at once;
up to 256 requests wait at most 5 s for a solver, then get 503. Bodies are
capped at --body-limit MiB (default 64). Ctrl-C stops the server.")]
pub struct ServeArgs {
    /// The port to listen on (0: any free port).
    #[arg(long, default_value_t = 8731)]
    pub port: u16,
    /// The address to listen on; anything but loopback lets other machines connect.
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Open the designer in a browser once the server listens ($BROWSER, else the desktop's opener).
    #[arg(long)]
    pub open: bool,
    /// Largest request body in MiB.
    #[arg(long, value_name = "MIB", default_value_t = 64)]
    pub body_limit: usize,
}

/// The commands that may open `url`, in the order tried: those of the
/// `BROWSER` environment variable (the convention `xdg-open` and Python's
/// `webbrowser` follow: commands separated by `:`, `%s` standing for the
/// address, else the address appended), then the desktop's opener.
fn openers(url: &str, browser: Option<&str>) -> Vec<Vec<String>> {
    let desktop = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(windows) {
        "explorer"
    } else {
        "xdg-open"
    };
    let mut commands: Vec<Vec<String>> = browser
        .unwrap_or("")
        .split(':')
        .map(|c| c.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .filter(|c| !c.is_empty())
        .map(|mut c| {
            if c.iter().any(|w| w.contains("%s")) {
                c.iter_mut().for_each(|w| *w = w.replace("%s", url));
            } else {
                c.push(url.to_string());
            }
            c
        })
        .collect();
    commands.push(vec![desktop.to_string(), url.to_string()]);
    commands
}

/// Opens `url` with the first of [`openers`] that starts; one that cannot
/// start, or exits with a failure, is a warning (the server runs on).
fn open(url: &str, out: &Output) {
    let browser = std::env::var("BROWSER").ok();
    let mut failures = Vec::new();
    for command in openers(url, browser.as_deref()) {
        let name = command.join(" ");
        match std::process::Command::new(&command[0])
            .args(&command[1..])
            .stdin(std::process::Stdio::null())
            .spawn()
        {
            Ok(mut child) => {
                // A browser run directly may live as long as its window.
                let (out, url) = (*out, url.to_string());
                let waited = std::thread::Builder::new()
                    .name("opener".into())
                    .spawn(move || {
                        let status = child.wait();
                        if let Some(status) = status.ok().filter(|s| !s.success()) {
                            out.warn(&format!(
                                "could not open a browser (`{name}` ended with {status}); open {url} yourself"
                            ));
                        }
                    });
                if waited.is_err() {
                    out.warn("cannot watch the browser's opener (out of threads)");
                }
                return;
            }
            Err(e) => failures.push(format!("`{name}`: {e}")),
        }
    }
    out.warn(&format!(
        "could not open a browser ({}); open {url} yourself",
        failures.join("; ")
    ));
}

pub fn run(args: &ServeArgs, timeout: Option<f64>, out: &Output) -> i32 {
    let deadline = match inshape::RunOptions::with_timeout_seconds(timeout) {
        Ok(o) => o.timeout().unwrap_or(inshape::RunOptions::DEFAULT_TIMEOUT),
        Err(e) => return out.error(&e.into()),
    };
    if args.body_limit == 0 || args.body_limit > 4096 {
        return out.error(&inshape::Error::Usage {
            message: format!("--body-limit {} is outside 1 to 4096 MiB", args.body_limit),
            help: "give e.g. --body-limit 64".into(),
        });
    }
    let config = inshape_serve::Config {
        bind: args.bind,
        port: args.port,
        limits: inshape_serve::Limits {
            body: args.body_limit << 20,
            deadline,
            ..inshape_serve::Limits::default()
        },
    };
    let served = inshape_serve::serve(&config, |addr: SocketAddr| {
        let url = format!("http://{addr}/");
        if !addr.ip().is_loopback() {
            out.warn(&format!(
                "listening on {addr}: other machines can reach this server (and run solves on it); use --bind 127.0.0.1 to keep it to this machine"
            ));
        }
        // The address goes to stdout even with -q: a script reads the port.
        out.print(&format!("inshape serve: {url} (Ctrl-C stops)\n"));
        if args.open {
            open(&url, out);
        }
    });
    match served {
        Ok(()) => EXIT_OK,
        Err(e) => {
            out.failure(
                "inshape::io::serve",
                &format!("cannot listen on {}:{}: {e}", args.bind, args.port),
                "choose another --port (0: any free one), or stop the program that uses it",
            );
            if e.kind() == std::io::ErrorKind::AddrInUse
                || e.kind() == std::io::ErrorKind::PermissionDenied
            {
                EXIT_USAGE
            } else {
                EXIT_FAILED
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::openers;

    #[test]
    fn browser_lists_substitute_the_address_or_append_it() {
        let url = "http://127.0.0.1:8731/";
        let got = openers(url, Some("firefox --new-tab %s::/usr/bin/open-it  -n"));
        assert_eq!(got.len(), 3, "{got:?}");
        assert_eq!(got[0], ["firefox", "--new-tab", url]);
        assert_eq!(got[1], ["/usr/bin/open-it", "-n", url]);
        // Last, the desktop's opener.
        assert_eq!(got[2][1], url);
        assert_eq!(openers(url, None), [got[2].clone()]);
        assert_eq!(openers(url, Some("")), [got[2].clone()]);
    }
}
