//! End-to-end: the console served over HTTPS by `headcal serve --tls-cert --tls-key` (a
//! certificate this test makes with rcgen), in headless Chromium: the page builds its
//! bridge address from its own origin, so it connects with `wss://` to the same port and
//! takes control with the token.
//!
//! Chromium does not trust the test's self-signed certificate; the browser runs with
//! `--ignore-certificate-errors` (a test-only flag: a technician's browser trusts the
//! bridge's certificate as docs/tls.md says). Skipped like console_e2e/ unless
//! HEADCAL_E2E=1 (or HEADCAL_E2E_REQUIRED=1).

use headcal_tests::e2e::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_console_over_https_connects_with_wss_and_takes_control() {
    if !should_run("console over HTTPS end-to-end test") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("headcal-https-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let made = rcgen::generate_simple_self_signed(vec!["127.0.0.1".to_string()]).unwrap();
    let (cert, key) = (dir.join("cert.pem"), dir.join("key.pem"));
    std::fs::write(&cert, made.cert.pem()).unwrap();
    std::fs::write(&key, made.signing_key.serialize_pem()).unwrap();
    let bridge = Bridge::start_with(
        "127.0.0.1:0",
        None,
        None,
        &[
            "--tls-cert",
            cert.to_str().unwrap(),
            "--tls-key",
            key.to_str().unwrap(),
        ],
    );
    let downloads = artifacts().join("downloads-https");
    std::fs::create_dir_all(&downloads).unwrap();
    let (_driver, c) = browser(
        &["--disable-gpu", "--ignore-certificate-errors"],
        &downloads,
    )
    .await;
    c.goto(&format!("https://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    let s = wait_state(&c, "the live console over HTTPS", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "live");
    let url = js(&c, "return document.getElementById('url-in').value").await;
    assert_eq!(
        url.as_str().unwrap(),
        format!("wss://{}/ws", bridge.addr),
        "the bridge address follows the page's scheme"
    );
    click(&c, "connect").await;
    wait_state(&c, "the bridge over wss", 15, |s| s["connected"] == true).await;
    let pill = js(&c, "return document.getElementById('conn').textContent").await;
    assert!(pill.as_str().unwrap().contains("in control"), "{pill}");
    shot(&c, "console-https").await;
    c.close().await.unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
