//! The `platoon` command line: one module per subcommand, each with its arguments and its
//! `run`. Its commands, flags and exit statuses are a contract other tools rely on (docs/cli.md,
//! "Commands").
//!
//! The commands share only what lies below them (the scenario arguments, the error type,
//! running and measuring a run, the outputs, the tables); none imports another, and `plant`
//! and `vehicle-agent` share [`child`].

mod agent_process;
mod bench;
mod bench_remote;
mod check_agent;
mod child;
mod clean;
mod compare;
mod plant;
mod recording;
mod remote_agent;
mod run;
mod schema;
mod show;
pub mod sweep;

pub use self::agent_process::main as vehicle_agent_main;
pub use self::plant::main as plant_main;

use crate::args::ScenarioArgs;
use crate::error::{exit_status, CliError};
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "platoon",
    version,
    about = "Multi-process simulator of a vehicle platoon under the robust bidirectional controller of Boo, Jo, Chwa"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario (default: the paper's simulation scenario, built in).
    Run(run::RunArgs),
    /// Run several controllers on one scenario and tabulate them next to the paper's numbers.
    Compare(compare::CompareArgs),
    /// Print the resolved scenario (after every override) as TOML.
    Show(ScenarioArgs),
    /// Print the JSON Schema of a resolved scenario.
    Schema,
    /// Remove what runs whose supervisor is gone (killed by SIGKILL) left in shared memory.
    Clean,
    /// Measure steps/s per platoon size: fused, the process floor, lockstep, lockstep recorded.
    Bench(bench::BenchArgs),
    /// Run a grid of runs over scenario keys, controllers, seeds and faults in parallel (fused,
    /// or lockstep processes with `--agent`); write one row per run (CSV, JSON), a summary over
    /// the seeds and a plot per metric.
    Sweep(sweep::SweepArgs),
    /// Check a vehicle program of your own for your CI: the protocol (joins, answers every
    /// step, ids, finite values, beacons, a clean exit) and the closed loop (straight road,
    /// the paper's curves among proposed and follow neighbours, V2V loss, a one-step delay).
    /// Exit 0 only if every check passes.
    CheckAgent(check_agent::CheckAgentArgs),
    /// Sum up a recording: duration, steps, channels, compression, metadata, the run's identity.
    Info(recording::info::InfoArgs),
    /// Tell a recorded run's story: identity, events in step order, metrics recomputed.
    Inspect(recording::inspect::InspectArgs),
    /// Write what is intact of a truncated recording as a finished, indexed copy.
    Recover(recording::recover::RecoverArgs),
    /// Draw the paper's figures of a recorded run as PNG files.
    Plot(recording::plot::PlotArgs),
    /// Export a recording for other tools: `--csv` writes one CSV per topic, a row per
    /// message, its fields flattened (`vehicles.3.x`), for MATLAB, R, pandas, spreadsheets;
    /// `--ros2` a rosbag2 directory for ROS 2's bag tools.
    Export(recording::export::ExportArgs),
    /// Drive a vehicle of a run on another host, over Zenoh: `--vehicle I --zenoh-connect
    /// tcp/HOST:PORT` (the run made the vehicle remote with `--remote`).
    Agent(remote_agent::AgentArgs),
    /// (internal) Run the Zenoh bridge of a remote vehicle of a supervised run.
    #[command(name = "__zenoh-bridge", hide = true)]
    ZenohBridge(remote_agent::BridgeRoleArgs),
    /// (internal) Run the plant of a supervised run.
    #[command(name = "__plant", hide = true)]
    Plant(plant::PlantRoleArgs),
    /// (internal) Run one vehicle agent of a supervised run.
    #[command(name = "__vehicle-agent", hide = true)]
    VehicleAgent(agent_process::AgentRoleArgs),
}

/// The whole `platoon` command: parses the arguments, runs the command, prints its error, and
/// returns the exit status. Nothing it prints panics: a closed or full stdout is exit 1 with the
/// cause on stderr, a closed or full stderr exit 1.
pub fn command_line() -> i32 {
    let code = match Cli::try_parse() {
        Ok(cli) => exit_status(execute(cli)),
        // --help and --version go to stdout
        Err(e) if !e.use_stderr() => {
            exit_status(crate::console::out(&e.render().to_string()).map_err(CliError::Stdout))
        }
        Err(e) => {
            crate::console::note!("{}", e.render().to_string().trim_end());
            e.exit_code()
        }
    };
    if code == 0 && crate::console::stderr_failed() {
        1
    } else {
        code
    }
}

/// Runs the command `cli` names.
pub fn execute(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Show(args) => show::run(&args),
        Command::Schema => schema::run(),
        Command::Clean => clean::run(),
        Command::Bench(args) => bench::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::CheckAgent(args) => check_agent::run(args),
        Command::Info(args) => recording::info::run(&args),
        Command::Inspect(args) => recording::inspect::run(&args),
        Command::Recover(args) => recording::recover::run(&args),
        Command::Plot(args) => recording::plot::run(&args),
        Command::Export(args) => recording::export::run(&args),
        Command::Agent(args) => remote_agent::run(&args),
        Command::ZenohBridge(args) => remote_agent::bridge(&args),
        Command::Plant(args) => plant::run(&args),
        Command::VehicleAgent(args) => agent_process::run(&args),
    }
}
