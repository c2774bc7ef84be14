fn main() {
    eprintln!("precompute: not built yet");
    std::process::exit(1);
}
