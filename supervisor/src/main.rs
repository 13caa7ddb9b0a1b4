fn main() {
    platoon::quiet_iceoryx2();
    std::process::exit(platoon::command_line());
}
