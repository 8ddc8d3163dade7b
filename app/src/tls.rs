//! HTTPS for the browsers around: browsers give a page WebGPU, a service worker and a
//! WebSocket to its own server only over HTTPS (or from the machine itself), so the browser app
//! served to a classroom's tablets goes over TLS.
//!
//! This machine makes its own certificate authority once, kept in the data folder, and at
//! each start a server certificate for its current addresses, signed by it. A tablet either
//! accepts the page's certificate once when its browser warns, or trusts the authority
//! (downloaded from the page server at [`crate::sync::live::AUTHORITY_PATH`], its fingerprint
//! shown in *Share*) and never sees a warning, offline use included. The authority may sign
//! for no name but `localhost` and `.local` ones (X.509 name constraints), so that a copy of
//! its key cannot stand in for a named site on the internet; addresses it may sign for any,
//! as a school's network may give public ones.

use std::io::{Read, Write};
use std::net::{IpAddr, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose,
    GeneralSubtree, IsCa, Issuer, KeyPair, KeyUsagePurpose, NameConstraints,
};
use rustls::ServerConfig;
use rustls::pki_types::{CertificateDer, PrivateKeyDer, PrivatePkcs8KeyDer};

/// How long a server certificate holds, days: one is made at each start, and Apple's
/// devices refuse any over 825 days (browsers, for public sites, over 398).
const SERVER_DAYS: i64 = 397;

/// How long the authority holds, days (ten years).
const AUTHORITY_DAYS: i64 = 3650;

/// The first byte of a TLS connection (a handshake record); a plain HTTP request starts
/// with a letter.
const HANDSHAKE: u8 = 0x16;

/// This machine's TLS: the authority and a server certificate for its addresses.
pub struct Identity {
    /// The authority's certificate, PEM, for tablets to trust.
    pub authority_pem: String,
    /// The SHA-256 fingerprint of the authority's certificate, as devices show it
    /// (`AB:CD:…`).
    pub fingerprint: String,
    /// The server's configuration.
    pub config: Arc<ServerConfig>,
}

impl Identity {
    /// The identity kept in `data_dir` (its authority made on first use), with a server
    /// certificate for `localhost`, loopback and `addresses`.
    pub fn load_or_make(data_dir: &Path, addresses: &[IpAddr]) -> anyhow::Result<Identity> {
        let (authority, key) = authority(&data_dir.join("tls"))?;
        let issuer = Issuer::new(authority_params(SystemTime::now()), &key);
        let mut names = vec!["localhost".to_string()];
        let mut ips: Vec<IpAddr> =
            vec![[127, 0, 0, 1].into(), std::net::Ipv6Addr::LOCALHOST.into()];
        ips.extend(addresses.iter().filter(|a| !a.is_unspecified()));
        ips.dedup();
        names.extend(ips.iter().map(IpAddr::to_string));
        let mut params = CertificateParams::new(names).context("the server's names")?;
        params
            .distinguished_name
            .push(DnType::CommonName, "geosketch");
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth];
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        params.use_authority_key_identifier_extension = true;
        let now = SystemTime::now();
        params.not_before = day(now, -1);
        params.not_after = day(now, SERVER_DAYS);
        let server_key = KeyPair::generate().context("making the server's key")?;
        let server = params
            .signed_by(&server_key, &issuer)
            .context("signing the server's certificate")?;
        let authority_der = pem_der(&authority)?;
        let config = ServerConfig::builder_with_provider(provider())
            .with_safe_default_protocol_versions()
            .context("the TLS versions")?
            .with_no_client_auth()
            .with_single_cert(
                vec![server.der().clone(), authority_der.clone()],
                PrivateKeyDer::Pkcs8(PrivatePkcs8KeyDer::from(server_key.serialize_der())),
            )
            .context("the server's certificate")?;
        Ok(Identity {
            fingerprint: fingerprint(&authority_der),
            authority_pem: authority,
            config: Arc::new(config),
        })
    }
}

/// The cryptography TLS uses here.
pub(crate) fn provider() -> Arc<rustls::crypto::CryptoProvider> {
    #[allow(
        deprecated,
        reason = "ring's key exchanges are not post-quantum; aws-lc-rs's are, but it is a heavy \
                  C build, and what the classroom's TLS guards is the page: a scene travels \
                  sealed by the pairing's own channel inside it"
    )]
    Arc::new(rustls::crypto::ring::default_provider())
}

/// The authority's certificate (PEM) and key kept in `dir`, made when there are none (or
/// they cannot be read: then a new one is made, and tablets must trust it anew).
fn authority(dir: &Path) -> anyhow::Result<(String, KeyPair)> {
    let (cert_path, key_path) = (dir.join("authority.pem"), dir.join("authority-key.pem"));
    let kept = std::fs::read_to_string(&cert_path)
        .ok()
        .zip(std::fs::read_to_string(&key_path).ok())
        .and_then(|(cert, key)| Some((cert, KeyPair::from_pem(&key).ok()?)))
        .filter(|(cert, _)| pem_der(cert).is_ok());
    if let Some(kept) = kept {
        return Ok(kept);
    }
    // The folder only this user may open (on Unix): it holds the authority's key.
    let mut folder = std::fs::DirBuilder::new();
    folder.recursive(true);
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut folder, 0o700);
    folder
        .create(dir)
        .with_context(|| format!("making {}", dir.display()))?;
    let key = KeyPair::generate().context("making the authority's key")?;
    let cert = authority_params(SystemTime::now())
        .self_signed(&key)
        .context("making the authority's certificate")?;
    for (path, text) in [(&key_path, key.serialize_pem()), (&cert_path, cert.pem())] {
        geosketch_core::file::write_atomic(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok((cert.pem(), key))
}

/// The authority's parameters: its name, what it may sign, for how long from `now`. The
/// issuer of a server certificate is built from the same name and key, so the name must not
/// change between versions.
fn authority_params(now: SystemTime) -> CertificateParams {
    let mut params = CertificateParams::default();
    let mut name = DistinguishedName::new();
    name.push(DnType::CommonName, "geosketch on this machine");
    name.push(DnType::OrganizationName, "geosketch");
    params.distinguished_name = name;
    params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    params.not_before = day(now, -1);
    params.not_after = day(now, AUTHORITY_DAYS);
    // Names only: a school's network may give public addresses, and an address outside a
    // constraint would make every tablet refuse the server's certificate.
    params.name_constraints = Some(NameConstraints {
        permitted_subtrees: vec![
            GeneralSubtree::DnsName("localhost".into()),
            GeneralSubtree::DnsName("local".into()),
        ],
        excluded_subtrees: Vec::new(),
    });
    params
}

/// The DER of the first certificate in `pem`.
fn pem_der(pem: &str) -> anyhow::Result<CertificateDer<'static>> {
    use rustls::pki_types::pem::PemObject as _;
    CertificateDer::from_pem_slice(pem.as_bytes()).context("not a certificate in PEM")
}

/// `AB:CD:…`, the SHA-256 of `der`.
fn fingerprint(der: &[u8]) -> String {
    let digest = ring::digest::digest(&ring::digest::SHA256, der);
    digest
        .as_ref()
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(":")
}

/// The start of the day `days` days from `now`'s (UTC), for a certificate's validity.
fn day(now: SystemTime, days: i64) -> time::OffsetDateTime {
    let today = now
        .duration_since(UNIX_EPOCH)
        .unwrap_or(Duration::ZERO)
        .as_secs() as i64
        / 86_400;
    let (y, m, d) = civil(today + days);
    rcgen::date_time_ymd(y, m, d)
}

/// The proleptic Gregorian date of a day counted from 1970-01-01.
fn civil(days: i64) -> (i32, u8, u8) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y as i32, m as u8, d as u8)
}

/// A connection a server took: in the clear, or TLS when its first byte opens a handshake.
pub enum Wire {
    /// Plain TCP.
    Plain(TcpStream),
    /// TLS over TCP.
    Sealed(Box<rustls::StreamOwned<rustls::ServerConnection, TcpStream>>),
}

impl Wire {
    /// Takes `stream`: TLS with `tls` when the client opens a handshake, else plain. Waits
    /// for the first byte as long as the stream's read timeout.
    pub fn accept(stream: TcpStream, tls: Option<&Arc<ServerConfig>>) -> std::io::Result<Wire> {
        let Some(tls) = tls else {
            return Ok(Wire::Plain(stream));
        };
        let mut first = [0u8; 1];
        let n = stream.peek(&mut first)?;
        if n == 0 || first[0] != HANDSHAKE {
            return Ok(Wire::Plain(stream));
        }
        let connection =
            rustls::ServerConnection::new(tls.clone()).map_err(std::io::Error::other)?;
        Ok(Wire::Sealed(Box::new(rustls::StreamOwned::new(
            connection, stream,
        ))))
    }

    /// Whether it is TLS.
    pub fn is_sealed(&self) -> bool {
        matches!(self, Wire::Sealed(_))
    }

    /// The TCP stream under it (for timeouts and shutdown).
    pub fn tcp(&self) -> &TcpStream {
        match self {
            Wire::Plain(s) => s,
            Wire::Sealed(s) => &s.sock,
        }
    }

    /// Ends the sending side: TLS says it is done (close_notify), then TCP.
    pub fn finish(&mut self) -> std::io::Result<()> {
        if let Wire::Sealed(s) = self {
            s.conn.send_close_notify();
            s.flush()?;
        }
        self.tcp().shutdown(std::net::Shutdown::Write)
    }
}

impl Read for Wire {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Wire::Plain(s) => s.read(buf),
            Wire::Sealed(s) => s.read(buf),
        }
    }
}

impl Write for Wire {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Wire::Plain(s) => s.write(buf),
            Wire::Sealed(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Wire::Plain(s) => s.flush(),
            Wire::Sealed(s) => s.flush(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn days_count_to_calendar_dates() {
        assert_eq!(civil(0), (1970, 1, 1));
        assert_eq!(civil(59), (1970, 3, 1));
        assert_eq!(civil(11_016), (2000, 2, 29));
        assert_eq!(civil(20_804), (2026, 12, 17));
        assert_eq!(civil(-1), (1969, 12, 31));
    }
}
