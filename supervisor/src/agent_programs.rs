//! A user's own programs as vehicles: `--agent VEHICLE=COMMAND` (split as a shell would, but
//! never run by one), merged with the scenario's `[[agents]]`, and checked before anything
//! starts: every program must exist and be executable, and the run must be one of processes.
//! `docs/AGENT-PROTOCOL.md` says what such a program must do.

use crate::args::Mode;
use platoon_model::{validate_agents, AgentSpec, KeyProblem, Scenario};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// Why the agents of a run cannot be started.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AgentSpecError {
    /// An `--agent` argument is not `VEHICLE=COMMAND`.
    #[error("--agent `{arg}`: {message}")]
    Argument { arg: String, message: String },
    /// An entry names a vehicle the platoon does not have, or one named before.
    #[error("{origin}: key `{key}`: {message}")]
    Invalid {
        origin: String,
        key: String,
        message: String,
    },
    /// The program of an entry cannot be run.
    #[error("{origin}: the program `{program}` {why}")]
    Program {
        origin: String,
        program: String,
        why: String,
    },
    /// A remote vehicle (`--remote`, `[remote]`) in a `platoon` built without Zenoh.
    #[error("{origin}: remote vehicles need a platoon built with Zenoh: `cargo build --release --features zenoh`")]
    NotBuilt { origin: String },
    /// Programs of the user's own run as processes: a fused run has none.
    #[error("{origin}: vehicle {vehicle} has an agent program of its own, which needs a run of processes (--mode lockstep or realtime); --mode {mode} runs the built-in agents in one process")]
    NeedsProcesses {
        origin: String,
        vehicle: usize,
        mode: &'static str,
    },
    /// A remote vehicle's bridge is a process: a fused run has none.
    #[error("{origin}: vehicle {vehicle} is remote (over Zenoh), which needs a run of processes (--mode lockstep or realtime); {what} runs the platoon in one process")]
    RemoteNeedsProcesses {
        origin: String,
        vehicle: usize,
        what: String,
    },
}

/// Splits `text` into words as a POSIX shell would, without expansions: blanks separate
/// words; `'...'` is literal; in `"..."` a backslash escapes `"`, `\`, `$` and `` ` ``;
/// elsewhere a backslash escapes the next character.
///
/// ```
/// use platoon::agent_programs::split_command;
/// assert_eq!(
///     split_command(r#"python3 "my agent.py" --gain='0.5 1' a\ b"#).unwrap(),
///     ["python3", "my agent.py", "--gain=0.5 1", "a b"]
/// );
/// assert!(split_command("python3 'open").is_err());
/// ```
pub fn split_command(text: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut word: Option<String> = None;
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        match c {
            ' ' | '\t' | '\n' => words.extend(word.take()),
            '\'' => {
                let w = word.get_or_insert_with(String::new);
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => w.push(c),
                        None => return Err("a single quote is not closed".into()),
                    }
                }
            }
            '"' => {
                let w = word.get_or_insert_with(String::new);
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(c @ ('"' | '\\' | '$' | '`')) => w.push(c),
                            Some('\n') => {}
                            Some(c) => {
                                w.push('\\');
                                w.push(c);
                            }
                            None => return Err("a double quote is not closed".into()),
                        },
                        Some(c) => w.push(c),
                        None => return Err("a double quote is not closed".into()),
                    }
                }
            }
            '\\' => match chars.next() {
                Some('\n') => {}
                Some(c) => word.get_or_insert_with(String::new).push(c),
                None => return Err("a backslash ends the command".into()),
            },
            c => word.get_or_insert_with(String::new).push(c),
        }
    }
    words.extend(word);
    Ok(words)
}

/// `VEHICLE=COMMAND` of `--agent`.
pub fn parse_agent_arg(arg: &str) -> Result<AgentSpec, AgentSpecError> {
    let err = |message: &str| AgentSpecError::Argument {
        arg: arg.to_string(),
        message: message.to_string(),
    };
    let (vehicle, command) = arg.split_once('=').ok_or_else(|| {
        err("expected VEHICLE=COMMAND, e.g. `3=python3 my_agent.py` (0 is the leader)")
    })?;
    let vehicle = vehicle.trim().parse::<usize>().map_err(|_| {
        err(&format!(
            "expected a vehicle id (0 is the leader) before `=`, got `{}`",
            vehicle.trim()
        ))
    })?;
    let command = split_command(command).map_err(|m| err(&m))?;
    if command.is_empty() {
        return Err(err("expected a command after `=`, got none"));
    }
    Ok(AgentSpec { vehicle, command })
}

/// Adds the `--agent` arguments to the scenario's `[[agents]]` (an argument replaces the
/// scenario's entry for its vehicle) and checks the result: vehicles of the platoon, each
/// once, every program runnable, and a run of processes.
pub fn add_agent_args(
    scenario: &mut Scenario,
    args: &[String],
    mode: Mode,
) -> Result<(), AgentSpecError> {
    let mut given: Vec<AgentSpec> = Vec::with_capacity(args.len());
    for (i, arg) in args.iter().enumerate() {
        let spec = parse_agent_arg(arg)?;
        if given.iter().any(|g| g.vehicle == spec.vehicle) {
            return Err(AgentSpecError::Argument {
                arg: arg.clone(),
                message: format!(
                    "vehicle {} already has an agent (--agent `{}`)",
                    spec.vehicle,
                    args[given
                        .iter()
                        .position(|g| g.vehicle == spec.vehicle)
                        .unwrap_or(i)]
                ),
            });
        }
        given.push(spec);
    }
    // on a copy: a scenario the check refuses is left as it was
    let mut agents = scenario.agents.clone();
    agents.retain(|a| !given.iter().any(|g| g.vehicle == a.vehicle));
    let first_given = agents.len();
    agents.extend(given);
    let origin = |i: usize| match i.checked_sub(first_given) {
        Some(g) => format!("--agent `{}`", args[g]),
        None => "scenario".to_string(),
    };
    validate_agents(&agents, scenario.platoon.followers).map_err(
        |KeyProblem { key, message }| {
            let i = key
                .strip_prefix("agents[")
                .and_then(|r| r.split(']').next())
                .and_then(|i| i.parse::<usize>().ok())
                .unwrap_or(0);
            AgentSpecError::Invalid {
                origin: origin(i),
                key,
                message,
            }
        },
    )?;
    for (i, a) in agents.iter().enumerate() {
        if mode == Mode::Fused {
            return Err(AgentSpecError::NeedsProcesses {
                origin: origin(i),
                vehicle: a.vehicle,
                mode: mode.name(),
            });
        }
        resolve_program(&a.command[0]).map_err(|why| AgentSpecError::Program {
            origin: origin(i),
            program: a.command[0].clone(),
            why,
        })?;
    }
    scenario.agents = agents;
    Ok(())
}

/// Applies `--remote VEHICLE,...` and `--zenoh-listen ENDPOINT` to the scenario's `[remote]`
/// and checks the result: vehicles of the platoon, each once, none with a program of its own,
/// a `tcp/HOST:PORT` endpoint, a run of processes, and a `platoon` built with Zenoh.
pub fn add_remote_args(
    scenario: &mut Scenario,
    remote: &[usize],
    listen: Option<&str>,
    mode: Mode,
) -> Result<(), AgentSpecError> {
    let invalid = |origin: &str, p: KeyProblem| AgentSpecError::Invalid {
        origin: origin.to_string(),
        key: p.key,
        message: p.message,
    };
    let mut spec = scenario.remote.clone();
    if !remote.is_empty() {
        spec.vehicles = remote.to_vec();
        spec.validate(scenario.platoon.followers)
            .map_err(|p| invalid("--remote", p))?;
    }
    if let Some(listen) = listen {
        spec.listen = listen.to_string();
        spec.validate(scenario.platoon.followers)
            .map_err(|p| invalid("--zenoh-listen", p))?;
    }
    let origin = match remote.is_empty() {
        true => "scenario",
        false => "--remote",
    };
    if let Some(&v) = spec
        .vehicles
        .iter()
        .find(|&&v| scenario.agent_command(v).is_some())
    {
        return Err(AgentSpecError::Invalid {
            origin: origin.to_string(),
            key: "remote.vehicles".into(),
            message: format!("vehicle {v} has an agent program of its own (--agent or [[agents]]); a remote vehicle's agent is the one that joins over Zenoh"),
        });
    }
    if let Some(&v) = spec.vehicles.first() {
        if mode == Mode::Fused {
            return Err(AgentSpecError::RemoteNeedsProcesses {
                origin: origin.to_string(),
                vehicle: v,
                what: "--mode fused".into(),
            });
        }
        if !cfg!(feature = "zenoh") {
            return Err(AgentSpecError::NotBuilt {
                origin: origin.to_string(),
            });
        }
    }
    scenario.remote = spec;
    Ok(())
}

/// Refuses a scenario with agent programs in a command that runs its scenarios fused
/// (`compare`, `bench`).
pub fn refuse_agents(scenario: &Scenario, command: &str) -> Result<(), AgentSpecError> {
    let remote = scenario
        .remote
        .vehicles
        .first()
        .map(|&vehicle| AgentSpecError::NeedsProcesses {
            origin: format!("platoon {command}: scenario `remote.vehicles`"),
            vehicle,
            mode: Mode::Fused.name(),
        });
    if let Some(e) = remote {
        return Err(e);
    }
    match scenario.agents.first() {
        Some(a) => Err(AgentSpecError::NeedsProcesses {
            origin: format!("platoon {command}: scenario `agents[0]`"),
            vehicle: a.vehicle,
            mode: Mode::Fused.name(),
        }),
        None => Ok(()),
    }
}

/// The executable `program` names: a path (with a `/`, from the working directory), or a
/// name looked up in `PATH`; why not, otherwise.
pub fn resolve_program(program: &str) -> Result<PathBuf, String> {
    if program.contains('/') {
        let p = Path::new(program);
        return executable(p).map(|()| p.to_path_buf());
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        let candidate = dir.join(program);
        if executable(&candidate).is_ok() {
            return Ok(candidate);
        }
    }
    Err(format!(
        "is not found in PATH ({})",
        std::env::var("PATH").unwrap_or_default()
    ))
}

/// `Ok` when `p` is a file this user may execute.
fn executable(p: &Path) -> Result<(), String> {
    let meta = std::fs::metadata(p).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "does not exist".to_string(),
        _ => format!("cannot be read: {e}"),
    })?;
    if !meta.is_file() {
        return Err("is not a file".into());
    }
    if meta.permissions().mode() & 0o111 == 0 {
        return Err("is not executable (no x permission)".into());
    }
    let c = std::ffi::CString::new(std::os::unix::ffi::OsStrExt::as_bytes(p.as_os_str()))
        .map_err(|_| "contains a NUL byte".to_string())?;
    // SAFETY: access reads a NUL-terminated path.
    if unsafe { libc::access(c.as_ptr(), libc::X_OK) } != 0 {
        return Err("is not executable by this user".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_split_like_a_shell_without_running_one() {
        let w = |s: &str| split_command(s).unwrap();
        assert_eq!(w("  a  b\tc "), ["a", "b", "c"]);
        assert_eq!(w("a'b c'd"), ["ab cd"]);
        assert_eq!(w(r#""a \"q\" \$x \n""#), [r#"a "q" $x \n"#]);
        assert_eq!(w("$HOME *.py ; rm"), ["$HOME", "*.py", ";", "rm"]);
        assert_eq!(w("''"), [""]);
        assert!(w("").is_empty());
        assert!(split_command("a \"b").is_err());
        assert!(split_command("a \\").is_err());
    }

    #[test]
    fn an_agent_argument_names_a_vehicle_and_a_command() {
        let a = parse_agent_arg("3=python3 examples/follow.py --x 1").unwrap();
        assert_eq!(a.vehicle, 3);
        assert_eq!(a.command, ["python3", "examples/follow.py", "--x", "1"]);
        for (bad, says) in [
            ("python3 x.py", "expected VEHICLE=COMMAND"),
            ("x=python3", "expected a vehicle id"),
            ("3=", "expected a command"),
            ("3=python3 'x", "single quote is not closed"),
        ] {
            let e = parse_agent_arg(bad).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn programs_are_checked_before_the_run() {
        let mut s = Scenario::paper_sim();
        let e = add_agent_args(&mut s, &["3=no-such-program-xyz".into()], Mode::Lockstep)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`no-such-program-xyz` is not found in PATH"),
            "{e}"
        );
        let e = add_agent_args(&mut s, &["3=./Cargo.toml".into()], Mode::Lockstep)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("does not exist") || e.contains("not executable"),
            "{e}"
        );
        let e = add_agent_args(&mut s, &["9=sh".into()], Mode::Lockstep)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("agents[0].vehicle") && e.contains("got 9"),
            "{e}"
        );
        let e = add_agent_args(&mut s, &["2=sh".into(), "2=sh".into()], Mode::Lockstep)
            .unwrap_err()
            .to_string();
        assert!(e.contains("already has an agent"), "{e}");
        let e = add_agent_args(&mut s, &["2=sh".into()], Mode::Fused)
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs a run of processes"), "{e}");
        assert!(
            s.agents.is_empty(),
            "a refused argument leaves the scenario as it was"
        );
        add_agent_args(&mut s, &["0=sh -c true".into()], Mode::Lockstep).unwrap();
        assert_eq!(s.agent_command(0).unwrap(), ["sh", "-c", "true"]);
        assert!(s.agent_command(1).is_none());
    }
}
