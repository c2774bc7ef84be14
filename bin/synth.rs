fn main() {
    eprintln!("synth: not built yet");
    std::process::exit(1);
}
