//! The plant process of a supervised run (the same code `platoon run` starts as `plant`).
fn main() {
    platoon::quiet_iceoryx2();
    std::process::exit(platoon::plant_main());
}
