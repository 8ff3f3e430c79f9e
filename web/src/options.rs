//! The console's URL parameters, read once at start-up. Plain Rust, so the parsing is
//! tested natively; a value that does not parse is reported on the page, never ignored.
//!
//! | parameter | meaning |
//! | --- | --- |
//! | `token` | the bridge's control token (implies live mode) |
//! | `ws` | the bridge's WebSocket URL (default: this page's host, `/ws`) |
//! | `mode` | `live` (without a token: observe, or type it) or `offline` |
//! | `method` | the calibration method (`systematic`, `broyden`, `broyden-safe`, `designed`) |
//! | `backend` | the 3D view's graphics API: `auto` (default), `webgpu`, `webgl2` |
//! | `msaa` | multisampling of the 3D view: `4` (default) or `1` |
//! | `scale` | the 3D view's resolution, `0.5` to `1` of the canvas (default: adaptive, see `quality`) |
//! | `view=off` | no 3D view (a browser without a usable GPU, or to measure the page alone) |

use headcal_core::Method;

/// Multisampling of the 3D view by default; `?msaa=1` turns it off (for slow or software
/// rasterisers).
pub const DEFAULT_SAMPLES: u32 = 4;

/// Which graphics API the 3D view uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// WebGPU if the browser gives an adapter, else WebGL2.
    Auto,
    WebGpu,
    WebGl2,
}

/// A `?backend=` value that names no graphics API.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend {0:?} (auto, webgpu, webgl2)")]
pub struct UnknownBackend(pub String);

impl std::str::FromStr for Backend {
    type Err = UnknownBackend;
    fn from_str(s: &str) -> Result<Self, UnknownBackend> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Backend::Auto),
            "webgpu" => Ok(Backend::WebGpu),
            "webgl2" | "webgl" | "gl" => Ok(Backend::WebGl2),
            other => Err(UnknownBackend(other.into())),
        }
    }
}

/// What the page's URL asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct PageOptions {
    pub token: Option<String>,
    pub ws_url: String,
    /// The bridge's address on this page's own origin: the example every refusal shows.
    pub example_url: String,
    pub live: bool,
    pub method: Option<Method>,
    pub backend: Backend,
    /// 1 or 4.
    pub samples: u32,
    /// A fixed resolution scale; `None`: adaptive (crate::quality).
    pub scale: Option<f64>,
    pub view: bool,
    /// One line per parameter that did not parse (its default was used).
    pub warnings: Vec<String>,
}

impl PageOptions {
    /// From the query's values (`get("token")` etc.; empty values count as absent) and the
    /// page's location (`protocol` like `"https:"`, `host` like `"127.0.0.1:8080"`).
    pub fn parse(get: impl Fn(&str) -> Option<String>, protocol: &str, host: &str) -> Self {
        let get = |k: &str| get(k).filter(|v| !v.trim().is_empty());
        let mut warnings = Vec::new();
        let token = get("token").map(|t| t.trim().to_string());
        let example_url = crate::live::default_url(
            protocol,
            if host.is_empty() {
                "127.0.0.1:8030"
            } else {
                host
            },
        );
        let ws_url = get("ws").unwrap_or_else(|| example_url.clone());
        let live = match get("mode").as_deref() {
            None => token.is_some(),
            Some("live") => true,
            Some("offline") => false,
            Some(other) => {
                warnings.push(format!("?mode={other}: live or offline"));
                token.is_some()
            }
        };
        let method = get("method").and_then(|m| {
            m.parse::<Method>()
                .map_err(|e| warnings.push(format!("?method={m}: {e}")))
                .ok()
        });
        let backend = get("backend").map_or(Backend::Auto, |b| {
            b.parse().unwrap_or_else(|e| {
                warnings.push(format!("?backend={b}: {e}"));
                Backend::Auto
            })
        });
        let samples = match get("msaa").as_deref() {
            None | Some("4") => DEFAULT_SAMPLES,
            Some("1") | Some("0") | Some("off") => 1,
            Some(other) => {
                warnings.push(format!("?msaa={other}: 1 or 4"));
                DEFAULT_SAMPLES
            }
        };
        let scale = get("scale").and_then(|v| match v.parse::<f64>() {
            Ok(x) if (0.5..=1.0).contains(&x) => Some(x),
            _ => {
                warnings.push(format!("?scale={v}: a number from 0.5 to 1"));
                None
            }
        });
        let view = match get("view").as_deref() {
            None | Some("on") => true,
            Some("off") => false,
            Some(other) => {
                warnings.push(format!("?view={other}: on or off"));
                true
            }
        };
        PageOptions {
            token,
            ws_url,
            example_url,
            live,
            method,
            backend,
            samples,
            scale,
            view,
            warnings,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(query: &[(&str, &str)]) -> PageOptions {
        PageOptions::parse(
            |k| {
                query
                    .iter()
                    .find(|(q, _)| *q == k)
                    .map(|(_, v)| v.to_string())
            },
            "http:",
            "10.0.0.2:8080",
        )
    }

    #[test]
    fn defaults_are_the_offline_demo_with_the_full_view() {
        let o = parse(&[]);
        assert!(!o.live);
        assert_eq!(o.ws_url, "ws://10.0.0.2:8080/ws");
        assert_eq!(
            o.example_url, "ws://10.0.0.2:8080/ws",
            "from the page's origin"
        );
        assert_eq!((o.backend, o.samples, o.view), (Backend::Auto, 4, true));
        assert!(o.warnings.is_empty());
    }

    #[test]
    fn a_token_means_live_and_every_option_is_read() {
        let o = parse(&[
            ("token", "abcdefgh"),
            ("ws", "ws://robot:9000/ws"),
            ("method", "designed"),
            ("backend", "WebGL2"),
            ("msaa", "1"),
            ("scale", "0.75"),
            ("view", "off"),
        ]);
        assert_eq!(o.scale, Some(0.75));
        assert!(o.live);
        assert_eq!(o.token.as_deref(), Some("abcdefgh"));
        assert_eq!(o.ws_url, "ws://robot:9000/ws");
        assert_eq!(o.example_url, "ws://10.0.0.2:8080/ws");
        assert_eq!(o.method, Some(Method::Designed));
        assert_eq!((o.backend, o.samples, o.view), (Backend::WebGl2, 1, false));
        assert!(o.warnings.is_empty(), "{:?}", o.warnings);
    }

    #[test]
    fn bad_values_fall_back_to_defaults_and_say_so() {
        let o = parse(&[
            ("method", "newton"),
            ("backend", "vulkan"),
            ("msaa", "8"),
            ("view", "maybe"),
            ("mode", "sideways"),
            ("scale", "2"),
        ]);
        assert_eq!(o.method, None);
        assert_eq!(o.scale, None);
        assert_eq!(
            (o.backend, o.samples, o.view, o.live),
            (Backend::Auto, 4, true, false)
        );
        assert_eq!(o.warnings.len(), 6, "{:?}", o.warnings);
        assert!(o.warnings.iter().any(|w| w.contains("vulkan")));
    }

    #[test]
    fn empty_values_count_as_absent() {
        let o = parse(&[("token", ""), ("backend", " ")]);
        assert!(!o.live);
        assert_eq!(o.token, None);
        assert!(o.warnings.is_empty());
    }

    #[test]
    fn a_page_served_over_https_talks_to_its_bridge_over_wss() {
        // `headcal serve --tls-cert … --tls-key …` serves the page and the WebSocket on one
        // port: the default bridge address follows the page's scheme.
        let o = PageOptions::parse(|_| None, "https:", "robot.lab:8443");
        assert_eq!(o.ws_url, "wss://robot.lab:8443/ws");
    }
}
