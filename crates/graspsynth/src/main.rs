use clap::Parser;

fn main() {
    let cli = graspsynth::Cli::parse();
    if let Err(e) = graspsynth::run(cli) {
        if let Some(graspsynth::ExitStatus(code)) = e.downcast_ref::<graspsynth::ExitStatus>() {
            std::process::exit(*code);
        }
        // The cause chain, skipping causes the message already quotes.
        let mut msg = e.to_string();
        for cause in e.chain().skip(1) {
            let c = cause.to_string();
            if !msg.contains(&c) {
                msg = format!("{msg}: {c}");
            }
        }
        eprintln!("error: {msg}");
        std::process::exit(1);
    }
}
