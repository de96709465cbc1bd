//! The `graspsynth` command line: subcommands as library functions so the
//! end-to-end tests can call them.

pub mod inspect;

pub use inspect::{inspect, InspectReport};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Grasp synthesis by required acceleration and equilibrium-force sets.
#[derive(Debug, Parser)]
#[command(name = "graspsynth", version, about)]
pub struct Cli {
    /// Subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a hand's joints, fingertip positions and Jacobians, M_r and g_r.
    Inspect(InspectArgs),
}

/// Arguments of `inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Hand URDF.
    pub urdf: PathBuf,
    /// Hand description (TOML); default: `<urdf stem>.toml` next to the URDF
    /// if present, else every leaf chain with a moving joint is a finger.
    #[arg(long)]
    pub hand: Option<PathBuf>,
    /// Joint values `name=value,...` (rad or m); others are 0 clamped into their limits.
    #[arg(long)]
    pub q: Option<String>,
    /// Gravity vector in the palm frame, m/s^2.
    #[arg(long, default_value = "0,0,-9.81", allow_hyphen_values = true)]
    pub gravity: String,
    /// Directories searched for ROS packages (`package://`), besides
    /// upward from the URDF and ROS_PACKAGE_PATH. Repeatable.
    #[arg(long = "package-path")]
    pub package_path: Vec<PathBuf>,
    /// Print JSON (format `graspsynth.inspect/1`, see docs/inspect.md).
    #[arg(long)]
    pub json: bool,
}

/// Load a hand with the command-line conventions.
pub fn load_hand_cli(
    urdf: &std::path::Path,
    hand: Option<&std::path::Path>,
    package_path: &[PathBuf],
) -> Result<model::Hand> {
    let description = match hand {
        Some(p) => Some(model::HandDesc::from_file(p)?),
        None => None,
    };
    let opts = model::LoadOptions {
        description,
        packages: model::PackagePaths::from_env().with_dirs(package_path),
        no_auto_description: false,
    };
    Ok(model::load_hand(urdf, &opts)?)
}

/// Run `inspect`, returning what it prints.
pub fn run_inspect(a: &InspectArgs) -> Result<String> {
    let hand = load_hand_cli(&a.urdf, a.hand.as_deref(), &a.package_path)?;
    let base = inspect::default_q(&hand);
    let q = match &a.q {
        Some(t) => model::parse_q_assignments(&hand, t, &base)?,
        None => base,
    };
    let g = inspect::parse_vec3(&a.gravity).context("--gravity")?;
    let r = inspect::inspect(&hand, &q, g)?;
    Ok(if a.json {
        serde_json::to_string_pretty(&r)? + "\n"
    } else {
        inspect::to_text(&r)
    })
}

/// Entry point of the binary.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Inspect(a) => {
            let out = run_inspect(&a)?;
            print!("{out}");
        }
    }
    Ok(())
}
