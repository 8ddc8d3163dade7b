//! `geosketch web`: serves the browser app to the browsers around ([`crate::pages`]).

use std::io::Write as _;
use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;

use crate::pages::{Build, PORT, Site, find_build, serve_until};
use crate::sync::live::AUTHORITY_PATH;
use crate::tls::Identity;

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
    #[command(flatten)]
    scheme: SchemeArgs,
}

/// HTTPS or not, for a page server.
#[derive(clap::Args, Debug)]
pub(super) struct SchemeArgs {
    /// Serve the page over HTTPS even on loopback (it is the default beyond it).
    #[arg(long, conflicts_with = "http")]
    https: bool,
    /// Serve the page in the clear even beyond loopback (browsers then give it neither
    /// WebGPU nor offline use).
    #[arg(long)]
    http: bool,
}

impl SchemeArgs {
    /// This machine's TLS identity when a page served on `address` goes over HTTPS, with a
    /// certificate for `shown`, the address tablets open.
    pub(super) fn identity(
        &self,
        address: SocketAddr,
        shown: IpAddr,
    ) -> anyhow::Result<Option<Arc<Identity>>> {
        if !(self.https || (!self.http && !address.ip().is_loopback())) {
            return Ok(None);
        }
        let dir = geosketch_platform::data_dir();
        let identity =
            Identity::load_or_make(&dir, &[shown]).context("making this machine's certificate")?;
        Ok(Some(Arc::new(identity)))
    }
}

/// The address tablets open for a server listening on `address`: this machine's address on
/// the network where it listens on all of them.
pub(super) fn shown(address: SocketAddr) -> SocketAddr {
    if address.ip().is_unspecified() {
        SocketAddr::new(crate::sync::live::local_address(), address.port())
    } else {
        address
    }
}

/// What a page server says of its certificate (or of its lack of one) when it starts.
pub(super) fn scheme_note(tls: Option<&Identity>, shown: SocketAddr) -> String {
    match tls {
        Some(identity) => format!(
            "browsers warn once about this machine's certificate; a tablet that trusts its \
             authority (https://{shown}/{AUTHORITY_PATH}, SHA-256 {}) does not\n",
            identity.fingerprint
        ),
        None if !shown.ip().is_loopback() => {
            "note: browsers draw with WebGPU and work offline only \
             on pages from localhost or over HTTPS; a tablet that opens this machine's address \
             over plain HTTP gets the page without them\n"
                .to_string()
        }
        None => String::new(),
    }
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
    let shown = shown(address);
    let tls = args.scheme.identity(address, shown.ip())?;
    let scheme = if tls.is_some() { "https" } else { "http" };
    let mut banner = if address.ip().is_unspecified() {
        format!(
            "serving the browser app on {scheme}://{shown}/ (and on port {} of this machine's other addresses)\n",
            address.port()
        )
    } else {
        format!("serving the browser app on {scheme}://{address}/\n")
    };
    banner.push_str(&scheme_note(tls.as_deref(), shown));
    banner.push_str(&format!("from {}\n", build.describe()));
    // The server goes on when nobody reads what it prints (its output closed).
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(banner.as_bytes()).and_then(|()| out.flush());
    drop(out);
    let site = Site {
        tls,
        ..Site::plain(build)
    };
    serve_until(listener, site, &AtomicBool::new(false))?;
    Ok(())
}
