//! The `exoplan` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use exoplan::config::{self, Config};

#[derive(Parser)]
#[command(
    name = "exoplan",
    version,
    about = "Vision-based collision-free swing planning for a lower-limb exoskeleton"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the documented default configuration, or check a configuration file.
    Config(ConfigArgs),
}

#[derive(Args)]
#[group(required = true, multiple = false)]
struct ConfigArgs {
    /// Print the full default configuration, every key commented.
    #[arg(long)]
    print_default: bool,
    /// Check FILE: parse it and validate every value.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Config(args) => {
            if args.print_default {
                print!("{}", config::DEFAULT_TOML);
            } else if let Some(path) = args.check {
                Config::load(&path).with_context(|| format!("config check failed for {}", path.display()))?;
                println!("{}: ok", path.display());
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
