use clap::Parser;

fn main() {
    platoon::quiet_iceoryx2();
    let cli = platoon::Cli::parse();
    if let Err(e) = platoon::execute(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
