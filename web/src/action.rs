//! The page's buttons as a typed set: each `data-action` of the template is one [`Action`],
//! parsed once where the click is heard, so the shell matches on variants (a typo in the
//! template is a test failure, not a debug line at run time).

use std::fmt;
use std::str::FromStr;

/// What a button asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// The red STOP (and Esc).
    Stop,
    /// The Offline demo tab.
    ModeOffline,
    /// The Live robot tab.
    ModeLive,
    /// Start the offline demo's simulated head.
    SimStart,
    /// Connect to the bridge with the token.
    Connect,
    /// Connect to the bridge to watch only.
    Watch,
    /// Ask the bridge for control.
    RequestControl,
    /// Close the link (or the simulated head).
    Disconnect,
    /// Hide the interrupted-run notice.
    DismissInterrupted,
    /// One iteration.
    Step,
    /// Run to the end.
    Run,
    /// Pause after the iteration in progress.
    Pause,
    /// End the run.
    Abort,
    /// Verify the result on the head.
    Verify,
    /// Apply the zero through the bridge.
    Apply,
    /// Download the JSON report.
    DownloadJson,
    /// Download the patched head-calib.xml.
    DownloadConfig,
    /// Copy the iCub export to the clipboard.
    Copy,
    /// Start the basin map.
    BasinStart,
    /// Stop the basin map.
    BasinStop,
}

impl Action {
    /// Every action, in the template's order of kinds.
    pub const ALL: [Action; 20] = [
        Action::Stop,
        Action::ModeOffline,
        Action::ModeLive,
        Action::SimStart,
        Action::Connect,
        Action::Watch,
        Action::RequestControl,
        Action::Disconnect,
        Action::DismissInterrupted,
        Action::Step,
        Action::Run,
        Action::Pause,
        Action::Abort,
        Action::Verify,
        Action::Apply,
        Action::DownloadJson,
        Action::DownloadConfig,
        Action::Copy,
        Action::BasinStart,
        Action::BasinStop,
    ];

    /// The `data-action` value in the template.
    pub fn name(self) -> &'static str {
        match self {
            Action::Stop => "stop",
            Action::ModeOffline => "mode-offline",
            Action::ModeLive => "mode-live",
            Action::SimStart => "sim-start",
            Action::Connect => "connect",
            Action::Watch => "watch",
            Action::RequestControl => "request-control",
            Action::Disconnect => "disconnect",
            Action::DismissInterrupted => "dismiss-interrupted",
            Action::Step => "step",
            Action::Run => "run",
            Action::Pause => "pause",
            Action::Abort => "abort",
            Action::Verify => "verify",
            Action::Apply => "apply",
            Action::DownloadJson => "dl-json",
            Action::DownloadConfig => "dl-config",
            Action::Copy => "copy",
            Action::BasinStart => "basin-start",
            Action::BasinStop => "basin-stop",
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A `data-action` no [`Action`] has.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown action {0:?}")]
pub struct UnknownAction(pub String);

impl FromStr for Action {
    type Err = UnknownAction;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Action::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| UnknownAction(s.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every button of the template names an action, and every action has its button.
    #[test]
    fn the_templates_buttons_are_the_actions() {
        let template = include_str!("dom/template.html");
        let named: Vec<&str> = template
            .split("data-action=\"")
            .skip(1)
            .map(|rest| rest.split('"').next().unwrap())
            .collect();
        assert!(named.len() >= Action::ALL.len(), "{named:?}");
        for n in &named {
            let a: Action = n.parse().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(a.name(), *n);
        }
        for a in Action::ALL {
            assert!(named.contains(&a.name()), "{a} has no button");
        }
        assert_eq!("Stop".parse::<Action>(), Err(UnknownAction("Stop".into())));
    }
}
