use clap::Parser;

fn main() {
    let cli = graspsynth::Cli::parse();
    if let Err(e) = graspsynth::run(cli) {
        if let Some(graspsynth::ExitStatus(code)) = e.downcast_ref::<graspsynth::ExitStatus>() {
            std::process::exit(*code);
        }
        // The cause chain, skipping causes the message already quotes.
        eprintln!("error: {}", graspsynth::batch::error_message(&e));
        std::process::exit(1);
    }
}
