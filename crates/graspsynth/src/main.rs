use clap::Parser;

fn main() {
    let cli = graspsynth::Cli::parse();
    if let Err(e) = graspsynth::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
