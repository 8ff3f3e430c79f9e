//! The command-line client's byte stream to a bridge: plain TCP for `ws://`, TLS (rustls,
//! the `ring` provider) for `wss://`, trusting `--tls-ca FILE` (a self-signed bridge's
//! certificate, or the lab's CA) or else the system's certificate store.

use rustls::pki_types::pem::{Error as PemError, PemObject};
use rustls::pki_types::{CertificateDer, ServerName};
use rustls::{ClientConfig, ClientConnection, RootCertStore, StreamOwned};
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Why a `wss://` connection cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum TrustError {
    /// The `--tls-ca` file cannot be read as PEM certificates.
    #[error("cannot read certificates from {path}: {source}")]
    Pem { path: String, source: PemError },
    /// The `--tls-ca` file holds no usable certificate.
    #[error("{path} holds no certificate rustls can use")]
    NoCertificate { path: String },
    /// The system's certificate store is empty or unreadable.
    #[error(
        "no trusted certificates in the system's store ({0}): pass the bridge's certificate with --tls-ca FILE"
    )]
    NoSystemRoots(String),
    /// The host is not a DNS name or IP address TLS can check a certificate against.
    #[error("{0:?} is not a host name a certificate can be checked against")]
    Host(String),
    /// The bridge's certificate is not signed by a trusted one (a self-signed bridge
    /// without `--tls-ca`), or not for this host, or expired.
    #[error(
        "the bridge's TLS certificate is not trusted ({0}): pass it, or the CA that signed it, with --tls-ca FILE (PEM), and connect by a name or address it was made for"
    )]
    Rejected(String),
    /// rustls refused the configuration.
    #[error("TLS set-up failed: {0}")]
    Rustls(#[from] rustls::Error),
}

/// The client's TLS trust: which certificates sign a bridge's.
#[derive(Clone, Debug, Default)]
pub struct Trust {
    /// A PEM file of trusted certificates; `None`: the system's store.
    pub ca: Option<PathBuf>,
}

impl Trust {
    /// The rustls configuration for this trust.
    pub fn config(&self) -> Result<Arc<ClientConfig>, TrustError> {
        let mut roots = RootCertStore::empty();
        match &self.ca {
            Some(path) => {
                let pem = |source| TrustError::Pem {
                    path: path.display().to_string(),
                    source,
                };
                let certs: Vec<CertificateDer> = CertificateDer::pem_file_iter(path)
                    .map_err(pem)?
                    .collect::<Result<_, _>>()
                    .map_err(pem)?;
                let (added, _) = roots.add_parsable_certificates(certs);
                if added == 0 {
                    return Err(TrustError::NoCertificate {
                        path: path.display().to_string(),
                    });
                }
            }
            None => {
                let found = rustls_native_certs::load_native_certs();
                let (added, _) = roots.add_parsable_certificates(found.certs);
                if added == 0 {
                    let why = found
                        .errors
                        .first()
                        .map_or("none found".to_string(), |e| e.to_string());
                    return Err(TrustError::NoSystemRoots(why));
                }
            }
        }
        let config = ClientConfig::builder_with_provider(crate::server::tls_provider())
            .with_safe_default_protocol_versions()?
            .with_root_certificates(roots)
            .with_no_client_auth();
        Ok(Arc::new(config))
    }
}

/// A connection to a bridge, plain or TLS.
pub enum ClientStream {
    Plain(TcpStream),
    Tls(Box<StreamOwned<ClientConnection, TcpStream>>),
}

impl ClientStream {
    /// Starts TLS to `host` over `sock` (the handshake runs in the first reads and writes).
    pub fn tls(
        sock: TcpStream,
        host: &str,
        config: Arc<ClientConfig>,
    ) -> Result<ClientStream, TrustError> {
        let name = ServerName::try_from(host.to_string())
            .map_err(|_| TrustError::Host(host.to_string()))?;
        let conn = ClientConnection::new(config, name)?;
        Ok(ClientStream::Tls(Box::new(StreamOwned::new(conn, sock))))
    }

    fn socket(&self) -> &TcpStream {
        match self {
            ClientStream::Plain(s) => s,
            ClientStream::Tls(s) => &s.sock,
        }
    }

    pub fn set_read_timeout(&self, t: Option<Duration>) -> io::Result<()> {
        self.socket().set_read_timeout(t)
    }
}

impl Read for ClientStream {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            ClientStream::Plain(s) => s.read(buf),
            ClientStream::Tls(s) => s.read(buf),
        }
    }
}

impl Write for ClientStream {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            ClientStream::Plain(s) => s.write(buf),
            ClientStream::Tls(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            ClientStream::Plain(s) => s.flush(),
            ClientStream::Tls(s) => s.flush(),
        }
    }
}
