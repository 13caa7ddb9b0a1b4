//! The plant process of a supervised run (the same code `platoon run` starts as `plant`).
fn main() {
    std::process::exit(platoon::plant_main());
}
