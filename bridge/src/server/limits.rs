//! The control token: a fresh one for `headcal serve` (its comparison and the message
//! rate are the session machine's, [`headcal_hub::Session`]).

/// The OS's random source failed: no token is made up from anything weaker.
#[derive(Debug, thiserror::Error)]
#[error(
    "the operating system's random source failed ({0}): no control token can be made; pass one with --token"
)]
pub struct TokenError(pub getrandom::Error);

/// A fresh 128-bit control token in hex, from the OS's random source (the `getrandom`
/// crate), with no fallback: if the source fails, so does this.
pub fn new_token() -> Result<String, TokenError> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(TokenError)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The warning `headcal serve` prints when it listens on `addr` beyond this machine
/// without TLS: the token (in the printed URL and every hello) then crosses the network
/// in clear. `None` on a loopback address or with TLS.
pub fn clear_text_warning(addr: std::net::SocketAddr, tls: bool) -> Option<String> {
    (!tls && !addr.ip().is_loopback()).then(|| {
        format!(
            "WARNING: listening on {addr} without TLS: the control token travels in clear over the network (in the console's URL and every hello); anyone on the network can read it and take control of the head. Use --tls-cert/--tls-key, or listen on 127.0.0.1."
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_hub::token_matches;

    #[test]
    fn tokens_compare_exactly() {
        let t = new_token().expect("the OS's random source");
        assert_eq!(t.len(), 32);
        assert!(t.chars().all(|c| c.is_ascii_hexdigit()));
        assert!(token_matches(Some(&t), &t));
        assert!(!token_matches(Some("x"), &t));
        assert!(!token_matches(None, &t));
        assert_ne!(new_token().expect("the OS random source"), t);
    }

    #[test]
    fn only_a_non_loopback_address_without_tls_warns() {
        let lan: std::net::SocketAddr = "0.0.0.0:8030".parse().unwrap();
        let lan6: std::net::SocketAddr = "[::]:8030".parse().unwrap();
        let lo: std::net::SocketAddr = "127.0.0.1:8030".parse().unwrap();
        let lo6: std::net::SocketAddr = "[::1]:8030".parse().unwrap();
        let w = clear_text_warning(lan, false).expect("a warning");
        assert!(w.contains("token travels in clear"), "{w}");
        assert!(clear_text_warning(lan6, false).is_some());
        assert_eq!(clear_text_warning(lan, true), None);
        assert_eq!(clear_text_warning(lo, false), None);
        assert_eq!(clear_text_warning(lo6, false), None);
    }
}
