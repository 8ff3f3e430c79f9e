//! TLS for `headcal serve --tls-cert FILE --tls-key FILE`: the PEM files into a rustls
//! server configuration (the `ring` provider), which the edge's tokio-rustls acceptor uses
//! (the edge tells a TLS client from plain HTTP sent to the TLS port by its first byte, and
//! refuses the latter with a clear plain-text 400).

use rustls::ServerConfig;
use rustls::pki_types::pem::{Error as PemError, PemObject};
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use std::path::Path;
use std::sync::Arc;

/// Why the certificate or key cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// A PEM file that cannot be read or holds nothing of the kind wanted.
    #[error("cannot read the {what} from {path}: {source}")]
    Pem {
        what: &'static str,
        path: String,
        source: PemError,
    },
    /// rustls refused the pair (a key that does not match the certificate, an unsupported
    /// key type).
    #[error("the certificate and key cannot be used together: {0}")]
    Config(#[from] rustls::Error),
}

fn pem_error(what: &'static str, path: &Path) -> impl FnOnce(PemError) -> TlsError {
    let path = path.display().to_string();
    move |source| TlsError::Pem { what, path, source }
}

/// The `ring` provider. rustls deprecates it for lacking post-quantum key exchange; the
/// other provider (aws-lc-rs) is a long C build that wants cmake, which this project's
/// machines lack. TLS 1.3 with X25519 still keeps the token from a lab network's
/// eavesdropper today.
#[allow(deprecated)]
pub fn provider() -> Arc<rustls::crypto::CryptoProvider> {
    Arc::new(rustls::crypto::ring::default_provider())
}

/// The server configuration for a certificate chain file and its private key file (PEM).
pub fn server_config(cert: &Path, key: &Path) -> Result<Arc<ServerConfig>, TlsError> {
    let chain = CertificateDer::pem_file_iter(cert)
        .and_then(|it| it.collect::<Result<Vec<_>, _>>())
        .map_err(pem_error("certificate chain", cert))?;
    if chain.is_empty() {
        return Err(pem_error("certificate chain", cert)(PemError::NoItemsFound));
    }
    let key = PrivateKeyDer::from_pem_file(key).map_err(pem_error("private key", key))?;
    let config = ServerConfig::builder_with_provider(provider())
        .with_safe_default_protocol_versions()?
        .with_no_client_auth()
        .with_single_cert(chain, key)?;
    Ok(Arc::new(config))
}
