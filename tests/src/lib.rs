//! What headcal's cross-crate integration and end-to-end tests (tests/tests/) share:
//! [`e2e`], the real `headcal serve` (built fresh for the run) and headless Chromium under
//! ChromeDriver, the page's state and clicks, and an independent observer on the bridge.

pub mod e2e;
