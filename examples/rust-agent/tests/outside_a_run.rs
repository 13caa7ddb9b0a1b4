//! The example agent started by hand, outside a `platoon run`: it exits 2 and names the
//! variable it misses. (Having an integration test also makes `cargo test --workspace` build
//! the example's binary, which `tests/open_vehicles_rust.rs` runs as a vehicle.)

use std::process::Command;

#[test]
fn outside_a_run_the_example_agent_exits_2_naming_the_missing_variable() {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_platoon-example-agent"));
    for (k, _) in std::env::vars() {
        if k.starts_with("PLATOON_") {
            cmd.env_remove(k);
        }
    }
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("PLATOON_SCENARIO is not set"), "{err}");
    assert!(err.contains("error:"), "{err}");
}
