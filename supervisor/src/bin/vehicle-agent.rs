//! A vehicle-agent process of a supervised run (the same code `platoon run` starts as
//! `vehicle-agent`).
fn main() {
    std::process::exit(platoon::vehicle_agent_main());
}
