//! The control token: a fresh one for `headcal serve` (its comparison and the message
//! rate are the session machine's, [`headcal_hub::Session`]).

/// A fresh 128-bit control token in hex, from the OS's random source. Falls back to the
/// std hasher's per-process random keys mixed with the clock where `/dev/urandom` is
/// missing (the token guards a loopback port, not a bank).
pub fn new_token() -> String {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    let from_os = std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .is_ok();
    if !from_os {
        use std::hash::{BuildHasher, Hasher};
        for (i, chunk) in bytes.chunks_mut(8).enumerate() {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_usize(i);
            h.write_u128(
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos()),
            );
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_hub::token_matches;

    #[test]
    fn tokens_compare_exactly() {
        let t = new_token();
        assert_eq!(t.len(), 32);
        assert!(token_matches(Some(&t), &t));
        assert!(!token_matches(Some("x"), &t));
        assert!(!token_matches(None, &t));
        assert_ne!(new_token(), t);
    }
}
