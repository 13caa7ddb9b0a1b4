//! `platoon agent --vehicle I --zenoh-connect tcp/HOST:PORT`: vehicle I's agent on another
//! host, joining a run whose bridge listens there (docs/remote.md, "A vehicle on another host"); and
//! the hidden `__zenoh-bridge` role, the bridge on the platoon's host.

use super::child::init_child_logging;
use crate::error::{CliError, RemoteCliError};
use clap::Args;

/// Arguments of `platoon agent`.
#[derive(Debug, Clone, Args)]
pub struct AgentArgs {
    /// The vehicle to drive (0 = the leader): one the run has made remote (`--remote`).
    #[arg(long)]
    pub vehicle: usize,
    /// The Zenoh endpoint of the vehicle's bridge on the platoon's host, `tcp/HOST:PORT`
    /// (`platoon run --zenoh-listen`, default port 7447; the n-th remote vehicle's is +n).
    #[arg(long, value_name = "tcp/HOST:PORT")]
    pub zenoh_connect: String,
    /// Answer every step at once with a zero control (no math): the benchmark floor.
    #[arg(long, hide = true)]
    pub floor: bool,
}

/// Arguments of the hidden `__zenoh-bridge` role.
#[derive(Debug, Clone, Args)]
pub struct BridgeRoleArgs {
    #[arg(long)]
    pub vehicle: usize,
    #[arg(long, value_name = "tcp/HOST:PORT")]
    pub listen: String,
}

/// `platoon agent`.
pub fn run(args: &AgentArgs) -> Result<(), CliError> {
    init_child_logging();
    platoon_model::split_endpoint(&args.zenoh_connect).map_err(|message| RemoteCliError::Flag {
        flag: "--zenoh-connect",
        message,
    })?;
    connect(args)
}

#[cfg(feature = "zenoh")]
fn connect(args: &AgentArgs) -> Result<(), CliError> {
    platoon_ipc::quiet_iceoryx2();
    vehicle_agent::remote::run_remote_agent(&args.zenoh_connect, args.vehicle, args.floor)
        .map(|steps| tracing::info!(vehicle = args.vehicle, steps, "remote agent: done"))
        .map_err(|source| {
            RemoteCliError::Agent {
                vehicle: args.vehicle,
                source,
            }
            .into()
        })
}

#[cfg(not(feature = "zenoh"))]
fn connect(_: &AgentArgs) -> Result<(), CliError> {
    Err(RemoteCliError::NotBuilt {
        what: "--zenoh-connect".into(),
    }
    .into())
}

/// `platoon __zenoh-bridge`.
pub fn bridge(args: &BridgeRoleArgs) -> Result<(), CliError> {
    init_child_logging();
    bridge_in_run(args)
}

#[cfg(feature = "zenoh")]
fn bridge_in_run(args: &BridgeRoleArgs) -> Result<(), CliError> {
    let env = super::child::run_environment()?;
    crate::bridge::run_bridge(&env, args.vehicle, &args.listen).map_err(|source| {
        tracing::error!("zenoh-bridge {}: {source}", args.vehicle);
        RemoteCliError::Bridge {
            vehicle: args.vehicle,
            source,
        }
        .into()
    })
}

#[cfg(not(feature = "zenoh"))]
fn bridge_in_run(_: &BridgeRoleArgs) -> Result<(), CliError> {
    Err(RemoteCliError::NotBuilt {
        what: "__zenoh-bridge".into(),
    }
    .into())
}
