//! What a page must never show: errors in the browser's console (an uncaught exception, a
//! 404), and accessibility faults (axe-core, fetched by scripts/setup.sh into tests/cache/).

use super::{js, root};
use fantoccini::Client;
use serde_json::{Value, json};

/// Starts collecting the page's uncaught errors and rejected promises (after a load).
pub async fn catch_errors(c: &Client) {
    js(
        c,
        "window.__errors = window.__errors || [];
         if (!window.__catching) {
           window.__catching = true;
           addEventListener('error', (e) => __errors.push('error: ' + e.message));
           addEventListener('unhandledrejection', (e) => __errors.push('rejection: ' + e.reason));
         }
         return 0",
    )
    .await;
}

/// The errors [`catch_errors`] has seen.
pub async fn caught_errors(c: &Client) -> Vec<String> {
    let v = js(c, "return window.__errors || []").await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap_or("").to_string())
        .collect()
}

/// ChromeDriver's `se/log`: the browser console's entries since the last call.
#[derive(Debug)]
struct BrowserLog;

impl fantoccini::wd::WebDriverCompatibleCommand for BrowserLog {
    fn endpoint(
        &self,
        base_url: &url::Url,
        session_id: Option<&str>,
    ) -> Result<url::Url, url::ParseError> {
        base_url.join(&format!(
            "session/{}/se/log",
            session_id.unwrap_or_default()
        ))
    }

    fn method_and_body(&self, _: &url::Url) -> (http::Method, Option<String>) {
        (
            http::Method::POST,
            Some(json!({"type": "browser"}).to_string()),
        )
    }
}

/// The browser console's entries (level, message) since the last call.
pub async fn browser_log(c: &Client) -> Vec<(String, String)> {
    let v = c.issue_cmd(BrowserLog).await.expect("the browser log");
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    (
                        e["level"].as_str().unwrap_or("").to_string(),
                        e["message"].as_str().unwrap_or("").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Which browser-log entries are faults of the page: a 404 (the favicon), a closure freed
/// under a callback; not the refused connections a test provokes on purpose.
pub fn page_faults(log: &[(String, String)]) -> Vec<String> {
    log.iter()
        .filter(|(_, m)| {
            m.contains("404") || m.contains("closure invoked") || m.contains("Uncaught")
        })
        .map(|(l, m)| format!("{l}: {m}"))
        .collect()
}

/// axe-core's source, or why it is missing.
fn axe_source() -> Result<String, String> {
    let p = root().join("tests/cache/axe-core/axe.min.js");
    std::fs::read_to_string(&p).map_err(|e| {
        format!(
            "{} ({e}): run scripts/setup.sh (npm pack axe-core@4)",
            p.display()
        )
    })
}

/// Runs axe-core on the page as it is; returns the serious and critical violations (rule,
/// impact, help, a few targets), or `None` when axe-core is not there (said; a failure
/// under HEADCAL_E2E_REQUIRED=1).
pub async fn axe(c: &Client) -> Option<Vec<Value>> {
    let src = match axe_source() {
        Ok(s) => s,
        Err(why) if std::env::var("HEADCAL_E2E_REQUIRED").as_deref() == Ok("1") => {
            panic!("the accessibility audit cannot run: axe-core is missing: {why}")
        }
        Err(why) => {
            eprintln!("SKIPPED the accessibility audit: axe-core is missing: {why}");
            return None;
        }
    };
    if js(c, "return typeof window.axe").await != json!("object") {
        c.execute(&src, vec![]).await.expect("inject axe-core");
    }
    let v = c
        .execute_async(
            "const done = arguments[arguments.length - 1];
             axe.run(document, { resultTypes: ['violations'] }).then((r) => done(
               r.violations.filter((v) => v.impact === 'serious' || v.impact === 'critical')
                 .map((v) => ({ id: v.id, impact: v.impact, help: v.help,
                   targets: v.nodes.slice(0, 4).map((n) => n.target.join(' ') + ': ' + n.failureSummary) }))),
               (e) => done([{ id: 'axe-error', impact: 'critical', help: String(e) }]));",
            vec![],
        )
        .await
        .expect("axe.run");
    Some(v.as_array().cloned().unwrap_or_default())
}
