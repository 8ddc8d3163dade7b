//! `geosketch sync serve` and `geosketch sync join`: live sync of a scene file between
//! devices on the local network.

use std::io::Write as _;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context as _, bail};

use crate::sync::channel::pairing_code;
use crate::sync::copy::SharedCopy;
use crate::sync::live::{Invitation, PORT, device_name};
use crate::sync::session::{self, Until};

/// `geosketch sync ...`.
#[derive(clap::Subcommand, Debug)]
pub(super) enum SyncCommand {
    /// Share a scene file with devices on the local network. Prints the address and the
    /// pairing code to join with; the file is written as edits arrive.
    Serve {
        /// The scene to share (.gsk keeps the history merges need; .json works too).
        scene: PathBuf,
        /// The address and port to listen on.
        #[arg(long, value_name = "ADDR:PORT", default_value_t = format!("0.0.0.0:{PORT}"))]
        listen: String,
        /// The pairing code devices join with (default: eight random digits, printed).
        #[arg(long)]
        token: Option<String>,
        /// Serve the browser app beside the sharing on this address too (as the app's Share
        /// does), and print the page's address that joins.
        #[arg(long, value_name = "ADDR:PORT")]
        page: Option<String>,
        #[command(flatten)]
        scheme: super::web::SchemeArgs,
        #[command(flatten)]
        device: DeviceArgs,
    },
    /// Join a shared scene: the local copy and the shared one merge both ways, and stay in
    /// sync (reconnecting when the network drops) until stopped.
    Join {
        /// The address the sharing device printed (ws://ADDR:PORT; ws:// and the port may be
        /// left out), or the text of the app's QR code (geosketch://join?url=...&code=...),
        /// which holds the code too.
        url: String,
        /// The local copy (made from the shared scene if there is none yet).
        scene: PathBuf,
        /// The pairing code the sharing device printed (in the QR code's text already).
        #[arg(long)]
        token: Option<String>,
        /// Exchange edits once, write the file and exit.
        #[arg(long)]
        once: bool,
        #[command(flatten)]
        device: DeviceArgs,
    },
}

/// What both sides take.
#[derive(clap::Args, Debug)]
pub(super) struct DeviceArgs {
    /// This device's name, shown to the others (default: the host name).
    #[arg(long)]
    name: Option<String>,
    /// Milliseconds between a change and the file's writing (edits are journalled at once).
    #[arg(long, default_value_t = 200, hide = true)]
    save_delay_ms: u64,
}

impl DeviceArgs {
    fn name(&self) -> String {
        self.name.clone().unwrap_or_else(device_name)
    }
}

fn open(scene: &Path, may_be_new: bool, device: &DeviceArgs) -> anyhow::Result<SharedCopy> {
    SharedCopy::open(
        scene,
        crate::document::fresh_replica(),
        may_be_new,
        Duration::from_millis(device.save_delay_ms),
        Box::new(|line| eprintln!("{line}")),
    )
}

/// The browser app served on `listen` beside the sharing at `sharing`, its joining address
/// printed.
fn serve_page(
    listen: &str,
    scheme: &super::web::SchemeArgs,
    sharing: std::net::SocketAddr,
    code: &str,
) -> anyhow::Result<crate::pages::PageServer> {
    let build = crate::pages::find_build()
        .context("no built browser app in web/dist to serve: build it with ./web/build")?;
    let address: std::net::SocketAddr = listen
        .parse()
        .with_context(|| format!("--page {listen:?} is not an ADDR:PORT"))?;
    let tls = scheme.identity(address, super::web::shown(address).ip())?;
    let inside = if sharing.ip().is_unspecified() {
        std::net::SocketAddr::new([127, 0, 0, 1].into(), sharing.port())
    } else {
        sharing
    };
    let site = crate::pages::Site {
        build,
        tls: tls.clone(),
        sync: Some(inside),
    };
    let server = crate::pages::PageServer::start(listen, site)?;
    let shown = super::web::shown(std::net::SocketAddr::new(address.ip(), server.port));
    let page = crate::sync::live::Page {
        url: format!(
            "{}://{shown}/",
            if tls.is_some() { "https" } else { "http" }
        ),
        fingerprint: tls.as_ref().map(|t| t.fingerprint.clone()),
    };
    let mut out = std::io::stdout().lock();
    let _ = write!(
        out,
        "page: {}\n{}",
        page.joining(code),
        super::web::scheme_note(tls.as_deref(), shown)
    );
    Ok(server)
}

pub(super) fn run(command: SyncCommand) -> anyhow::Result<()> {
    match command {
        SyncCommand::Serve {
            scene,
            listen,
            token,
            page,
            scheme,
            device,
        } => {
            let code = match token {
                Some(t) if t.trim().is_empty() => bail!("--token must not be empty"),
                Some(t) => t,
                None => pairing_code(),
            };
            if code.is_empty() {
                bail!("this system gives no randomness for a pairing code; pass --token");
            }
            let copy = Arc::new(open(&scene, false, &device)?);
            let listener = TcpListener::bind(&listen)
                .with_context(|| format!("could not listen on {listen}"))?;
            let at = listener.local_addr()?;
            let shown = if at.ip().is_unspecified() {
                format!("ws://THIS-DEVICE:{}", at.port())
            } else {
                format!("ws://{at}")
            };
            // A reader that stopped reading (a script that took the address) is no reason to
            // stop sharing.
            let _ = write!(
                std::io::stdout().lock(),
                "sharing {} at {shown}\npairing code: {code}\njoin with: geosketch sync join {shown} COPY.gsk --token {code}\n",
                scene.display()
            );
            let _pages = match page {
                Some(listen) => Some(serve_page(&listen, &scheme, at, &code)?),
                None => None,
            };
            let _ = std::io::stdout().flush();
            let stop = Arc::new(AtomicBool::new(false));
            let name = device.name();
            let serving = {
                let (copy, stop) = (copy.clone(), stop.clone());
                std::thread::spawn(move || session::serve(listener, copy, code, name, stop))
            };
            loop {
                if serving.is_finished() {
                    copy.finish()?;
                    return match serving.join() {
                        Ok(r) => Ok(r?),
                        Err(_) => bail!("the sharing stopped unexpectedly"),
                    };
                }
                if let Err(e) = copy.keep() {
                    eprintln!("warning: {e:#}");
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        SyncCommand::Join {
            url,
            scene,
            token,
            once,
            device,
        } => {
            let invitation = match &token {
                _ if url.trim().starts_with("geosketch://") => Invitation::parse(&url, ""),
                Some(t) => Invitation::parse(&url, t),
                None => bail!(
                    "--token is needed with an address: the pairing code the sharing device printed"
                ),
            }
            .map_err(anyhow::Error::msg)?;
            if let Some(t) = &token
                && t.trim() != invitation.code
            {
                bail!("--token is not the code the invitation holds");
            }
            let Invitation { url, code: token } = invitation;
            let copy = Arc::new(open(&scene, true, &device)?);
            let stop = Arc::new(AtomicBool::new(false));
            let until = if once {
                Until::Exchanged
            } else {
                Until::Stopped
            };
            let name = device.name();
            let joining = {
                let (copy, stop) = (copy.clone(), stop.clone());
                std::thread::spawn(move || {
                    session::join(
                        &url,
                        &copy,
                        &token,
                        &name,
                        until,
                        Duration::from_secs(15),
                        &stop,
                    )
                })
            };
            loop {
                if joining.is_finished() {
                    let result = joining.join();
                    copy.finish()?;
                    return match result {
                        Ok(Ok(())) => {
                            eprintln!("in sync; wrote {}", scene.display());
                            Ok(())
                        }
                        Ok(Err(e)) => Err(anyhow::Error::new(e).context("could not sync")),
                        Err(_) => bail!("the sync stopped unexpectedly"),
                    };
                }
                if let Err(e) = copy.keep() {
                    eprintln!("warning: {e:#}");
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}
