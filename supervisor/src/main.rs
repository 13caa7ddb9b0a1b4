use clap::Parser;

fn main() {
    let cli = platoon::Cli::parse();
    if let Err(e) = platoon::execute(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
