//! `geosketch web`: serves the browser app to the browsers around ([`crate::pages`]).

use std::io::Write as _;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;

use crate::pages::{Build, PORT, find_build, serve_until};

/// `geosketch web`'s options.
#[derive(clap::Args, Debug)]
pub(super) struct WebArgs {
    /// The address and port to listen on (0.0.0.0 for every network of this machine).
    #[arg(long, value_name = "ADDR:PORT", default_value_t = format!("0.0.0.0:{PORT}"))]
    listen: String,
    /// The built browser app to serve (default: web/dist under the working folder, else
    /// beside this program's checkout, else the copy this program carries, if it was built
    /// with the embed-web feature).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

/// Runs the server until the process is stopped.
pub(super) fn run(args: WebArgs) -> anyhow::Result<()> {
    let build = match args.dir {
        Some(d) => Build::folder(&d)?,
        None => find_build().context(
            "no built browser app in web/dist: build it with ./web/build, or name its folder with --dir",
        )?,
    };
    let listener =
        TcpListener::bind(&args.listen).with_context(|| format!("listening on {}", args.listen))?;
    let address = listener.local_addr().context("the listening address")?;
    let mut banner = if address.ip().is_unspecified() {
        format!(
            "serving the browser app on http://127.0.0.1:{port}/ (this machine) and on port {port} of this machine's network addresses\n",
            port = address.port()
        )
    } else {
        format!("serving the browser app on http://{address}/\n")
    };
    if !address.ip().is_loopback() {
        banner.push_str(
            "note: browsers draw with WebGPU and work offline only on pages from localhost or over HTTPS; \
             a tablet that opens this machine's address over plain HTTP gets the page without them\n",
        );
    }
    banner.push_str(&format!("from {}\n", build.describe()));
    // The server goes on when nobody reads what it prints (its output closed).
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(banner.as_bytes()).and_then(|()| out.flush());
    drop(out);
    serve_until(listener, build, &AtomicBool::new(false))?;
    Ok(())
}
