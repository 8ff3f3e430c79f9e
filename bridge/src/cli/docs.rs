//! `headcal completions` and `headcal man`: the shell completions and the man pages, made
//! from the command line's own definition (clap_complete, clap_mangen), so they never
//! disagree with `--help`. scripts/dist.sh ships both in the release tarball.

use super::Cli;
use anyhow::Context;
use clap::CommandFactory;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell, e.g. `headcal completions bash > /etc/bash_completion.d/headcal`.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, clap::Args)]
pub struct ManArgs {
    /// Write headcal.1 and headcal-<subcommand>.1 into this folder (created if needed);
    /// without it, headcal.1 goes to stdout.
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

/// Prints the completion script of `args.shell` on stdout.
pub fn completions(args: CompletionsArgs) -> anyhow::Result<ExitCode> {
    let mut cmd = Cli::command();
    clap_complete::generate(args.shell, &mut cmd, "headcal", &mut std::io::stdout());
    Ok(ExitCode::SUCCESS)
}

/// Writes the man pages (module docs).
pub fn man(args: ManArgs) -> anyhow::Result<ExitCode> {
    let cmd = Cli::command();
    match args.dir {
        None => {
            clap_mangen::Man::new(cmd)
                .render(&mut std::io::stdout())
                .context("writing headcal.1 to stdout")?;
        }
        Some(dir) => {
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            clap_mangen::generate_to(cmd, &dir)
                .with_context(|| format!("writing the man pages into {}", dir.display()))?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completions_and_man_pages_name_every_subcommand() {
        let mut cmd = Cli::command();
        let mut bash = Vec::new();
        clap_complete::generate(clap_complete::Shell::Bash, &mut cmd, "headcal", &mut bash);
        let bash = String::from_utf8(bash).unwrap();
        let mut page = Vec::new();
        clap_mangen::Man::new(Cli::command())
            .render(&mut page)
            .unwrap();
        let page = String::from_utf8(page).unwrap();
        assert!(page.starts_with(".ie"), "{}", &page[..80.min(page.len())]);
        for sub in ["serve", "calibrate", "export", "completions", "man"] {
            assert!(bash.contains(sub), "bash completions miss {sub}");
            assert!(page.contains(sub), "headcal.1 misses {sub}");
        }
        assert!(bash.contains("--web"), "serve's options are completed");
    }
}
