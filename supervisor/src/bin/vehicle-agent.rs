//! A vehicle-agent process of a supervised run (the same code `platoon run` starts as
//! `vehicle-agent`).
fn main() {
    platoon::quiet_iceoryx2();
    std::process::exit(platoon::vehicle_agent_main());
}
